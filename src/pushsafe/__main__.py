"""``python -m pushsafe``: the same as the ``pushsafe`` command."""

import sys

from .cli import main

sys.exit(main())
