"""planexec baselines (see DESIGN.md)."""
