# Goal labels from the detector (paper): a frame gets r^c = 1 when its score for class c is in the top
# `quantile` fraction of all frames of the dataset, else 0.
source: detector
quantile: 0.10
views: [0]                # views scored (an image's score is the max over them); [0,1,2,3] for 4-view tours
