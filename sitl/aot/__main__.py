"""``python -m sitl.aot build | status``: the stable name of ``python -m sitl.compile``."""

from sitl.compile.__main__ import main

raise SystemExit(main())
