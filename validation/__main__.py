"""``python -m validation [CASE ...] --tier T ...``: the ``taichi-isph validate`` command on its own."""

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
