"""``python -m reproduce``: every validation case at a tier (fresh results reused), then the report."""
