"""What a sweep's results say: statistics, the report, plots."""
