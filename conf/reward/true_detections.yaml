# Ablation: r^c = 1 where the simulator says class c is visible in the frame (needs ground truth; V_syn only).
source: true_detections
