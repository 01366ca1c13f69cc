"""``python -m awevsm.cli``: the same as the ``awevsm`` command."""

import sys

from awevsm.cli.app import main

sys.exit(main())
