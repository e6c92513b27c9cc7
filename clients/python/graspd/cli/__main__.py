"""``python -m graspd.cli``: the same as the ``graspd`` command."""

import os
import sys

from graspd.cli import main

os.environ.setdefault("PYTHONUNBUFFERED", "1")
sys.exit(main())
