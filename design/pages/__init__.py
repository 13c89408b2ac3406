"""The review PDFs (the only package that imports matplotlib) and the reports stage."""
