"""Many seeds of many experiments: the sweep, its Dask cluster backend, the results ledger."""
