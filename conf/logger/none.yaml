# @package logger.none
# no metrics logged (result.json and plots are still written); not listed beside other loggers
defaults:
  - none_schema
  - _self_
