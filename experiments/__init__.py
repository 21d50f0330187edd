"""Experiments: the runner (the one ask -> evaluate -> tell loop), sweeps and the results store."""
