"""Named experiments (the thesis's chapter 5) and the runner: one run, one path."""
