"""planexec training (see DESIGN.md)."""
