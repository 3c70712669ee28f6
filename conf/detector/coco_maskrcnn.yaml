# D_coco of the paper: torchvision maskrcnn_resnet50_fpn with MS-COCO weights from a LOCAL file (nothing is
# downloaded). COCO bed/chair/couch/dining table/toilet map to our classes; person scores are kept.
defaults:
  - /schema/detector/coco_maskrcnn@_here_   # typed keys (vlv.schema): a misspelt key fails at compose
  - _self_
_target_: vlv.labels.coco.save_detector_spec
name: coco_maskrcnn
weights_path: ${oc.env:VLV_COCO_WEIGHTS,null}   # state dict of maskrcnn_resnet50_fpn (91 classes)
min_size: 800             # Mask R-CNN's resize (COCO default 800/1333); smaller is faster on a CPU
max_size: 1333
batch_size: 4
score_threshold: 0.05     # detections kept by the ROI heads
detections_per_img: 100
mask_threshold: 0.5
eval_images: ${scale.detector.eval_images}   # held-out E_test renders for evaluate_detector
