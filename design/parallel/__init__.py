"""Worker pools as a user meets them: progress, clean stops on signals."""
