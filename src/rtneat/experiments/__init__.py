"""Named experiments (the thesis's chapter 5), the runner, plots and reports."""
