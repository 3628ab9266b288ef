# CSV files under the run folder (default)
name: csv
