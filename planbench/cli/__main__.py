"""``python -m planbench.cli``: the same as the ``planbench`` command."""
from planbench.cli import program

program()
