"""Campaigns: many flights from one file, flown on every core or a Dask cluster, and their stats."""
