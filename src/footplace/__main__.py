"""``python -m footplace``: the ``footplace`` command (:func:`footplace.cli.main`)."""

from footplace.cli import main

raise SystemExit(main())
