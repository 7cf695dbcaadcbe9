"""The benchmark suite above the library: runs, sweeps over parameters and seeds, Dask clusters, soak tests, reports."""
