"""``python -m safe_deepc_gym``: the ``safe-deepc`` command line."""

from __future__ import annotations

import sys

from safe_deepc_gym.cli import main

if __name__ == "__main__":
    sys.exit(main())
