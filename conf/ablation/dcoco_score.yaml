# @package _global_
# Also use the detector score when choosing short-term goals (l2 = 1).
ablation: {name: dcoco_score, true_actions: false}
nav: {l2: 1.0}
