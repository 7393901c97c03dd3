"""``python -m cli``: the ``twin`` command."""
import sys

from cli import main

sys.exit(main())
