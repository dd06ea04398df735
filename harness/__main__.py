"""`python -m harness ...` is the `harness` command."""

import sys

from harness.commands.cli import main

sys.exit(main())
