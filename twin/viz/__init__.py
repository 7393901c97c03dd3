"""What people look at: plots, videos, the rendered runs, every folder's index.html and the report."""
