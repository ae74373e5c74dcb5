"""The evaluation harness: replay skills at held-out goal locations, count
beans, measure placement, run trials locally or on a Dask cluster."""
