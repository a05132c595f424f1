"""``python -m hybridlap``: the same command line as the ``hybridlap`` script."""

import sys

from hybridlap.cli import main

sys.exit(main())
