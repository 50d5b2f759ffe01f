"""``python -m afsmc``: the same as the ``afsmc`` command."""
from .cli import main

raise SystemExit(main())
