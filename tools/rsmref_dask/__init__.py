"""rsmref-dask: `rsmref reference` renders split into --tile slices and scheduled on Dask (docs/distributed.md)."""
