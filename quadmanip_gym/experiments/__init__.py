"""The paper's experiments and the campaigns: runs, results, report, plots, demo, robustness, gaits, safety, limits and the job pool."""
