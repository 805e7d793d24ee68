"""``python -m sklearn_mocap``: the same as the ``sklearn-mocap`` command."""

import sys

from .cli import main

sys.exit(main())
