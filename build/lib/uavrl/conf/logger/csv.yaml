# CSV files under the run folder (default): metrics/scalars/<name>.csv
defaults:
  - csv_schema
  - _self_

name: csv
