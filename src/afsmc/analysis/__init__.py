"""Layer 5: metrics, plots and reports (the paper's figures and Table 3)."""
