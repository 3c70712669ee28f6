# No learned value function: the classical baselines (Topological Exploration, Detection Seeker).
name: none
views: 1
