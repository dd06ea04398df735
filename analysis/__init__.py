"""Statistics and tables over episode records."""
