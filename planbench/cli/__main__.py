"""``python -m planbench.cli``: the same as the ``planbench`` command."""
import sys

from planbench.cli import main

sys.exit(main())
