# Learners start from random weights (the default).
name: none
