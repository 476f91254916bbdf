"""``python -m regfb_codegen.tools.bench``: the benchmark from the command line (the options of
``regfb bench``, :func:`regfb_codegen.tools.bench.report.main`)."""

import sys

from regfb_codegen.tools.bench.report import main

__all__: list[str] = []

sys.exit(main())
