"""What the studies write: figures and files."""
