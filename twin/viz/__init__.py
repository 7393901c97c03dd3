"""What people look at: plots, videos, the rendered runs and the report."""
