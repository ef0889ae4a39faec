"""``python -m hbvs``."""

from hbvs.cli import main

raise SystemExit(main())
