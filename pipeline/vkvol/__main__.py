"""`python -m vkvol ...` is the `vkvol` command."""

import sys

from vkvol.cli import main

sys.exit(main())
