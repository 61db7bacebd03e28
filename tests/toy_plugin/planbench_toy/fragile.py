"""A plugin that imports in the parent but not in a worker (when TOY_FRAGILE is set): the campaign must stop."""
import os

if os.environ.get("TOY_FRAGILE") and os.environ.get("PLANBENCH_SANDBOX"):
    raise ImportError("toy-fragile cannot load its native library in this process")
