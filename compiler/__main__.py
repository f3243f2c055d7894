"""``python -m cellsynth.compiler`` runs the ``cellsynth`` command line."""

import sys

from ._cli import main

sys.exit(main())
