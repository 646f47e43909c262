# @package _global_
# The paper's setup: NCLT Cam5, train 2012-03-31, test 2012-08-04, AlexNet (ImageNet) fc6,
# K = 728. Needs dataset.root and AlexNet weights (extractor.weights=path
# extractor.weights_path=... when offline). Sweep the four strategies with
#   vpcframe -m experiment=paper_nclt dataset.root=/data/nclt \
#     strategy=time,location,time_appearance,location_appearance
defaults:
  - override /dataset: nclt
  - override /extractor: alexnet
dataset:
  camera: 5
  train_date: "2012-03-31"
  test_date: "2012-08-04"
strategy:
  K: 728
trainer:
  max_epochs: 10
