"""Many runs on Ray actors: specs, workers, the results table, summaries and claims."""
