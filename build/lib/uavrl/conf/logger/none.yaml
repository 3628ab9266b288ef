# no metrics logged (result.json and plots are still written)
defaults:
  - none_schema
  - _self_

name: none
