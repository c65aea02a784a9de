"""The command line: its commands and hostile arguments."""
