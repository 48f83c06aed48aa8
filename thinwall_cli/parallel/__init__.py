"""Parallel execution over speeds (joblib loky or dask.distributed), worker watch and the
activity reports of long tasks."""
