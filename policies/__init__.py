"""planexec policies (see DESIGN.md)."""
