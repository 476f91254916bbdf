"""``python -m regfb_codegen`` runs the command line."""

import sys

from regfb_codegen.cli import main

sys.exit(main())
