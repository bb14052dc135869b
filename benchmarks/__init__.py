"""Speed, accuracy and stability studies (run with ``python -m benchmarks.<study>``)."""
