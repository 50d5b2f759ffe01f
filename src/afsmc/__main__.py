"""``python -m afsmc``: the same as the ``afsmc`` command."""
from .cli import console_main

raise SystemExit(console_main())
