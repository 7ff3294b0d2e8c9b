"""Shipped domains."""
