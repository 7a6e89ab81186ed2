"""``python -m bridge.cli``: the ``sitl`` command."""

from bridge.cli.main import main

raise SystemExit(main())
