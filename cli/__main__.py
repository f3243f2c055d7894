"""``python -m cellsynth``: the command line."""

import sys

from ._main import main

sys.exit(main())
