"""Learners and baselines. One module per algorithm family; `catalog` maps names to runners."""
