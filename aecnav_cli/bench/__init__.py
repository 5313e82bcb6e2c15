"""Episodes, metrics, executors, ablation grids and reports."""
