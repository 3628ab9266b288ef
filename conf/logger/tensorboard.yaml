# @package logger.tensorboard
# TensorBoard event files under the run folder: tensorboard/events.out.tfevents.* (pip install
# 'uavrl[tensorboard]'; view with tensorboard --logdir runs/train). Beside the csv logger:
# logger=[csv,tensorboard]
defaults:
  - tensorboard_schema
  - _self_
