"""Jobs: the store (SQLite or PostgreSQL), the workers that run them, the Dask executor, callbacks."""
