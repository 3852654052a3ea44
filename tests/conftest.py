"""Shared test settings (the shared expensive runs are session fixtures in their files)."""
