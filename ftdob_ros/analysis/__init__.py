"""Metrics tables, comparisons and figures for offline results and recorded bags alike."""
