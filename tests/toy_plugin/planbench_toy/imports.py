"""Appends this process's PID to TOY_IMPORT_LOG when imported: shows which processes imported the plugins."""
import os

if os.environ.get("TOY_IMPORT_LOG"):
    with open(os.environ["TOY_IMPORT_LOG"], "a") as f:
        f.write(f"{os.getpid()}\n")
