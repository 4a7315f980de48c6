"""``python -m simbridge`` runs the simbridge command line."""

from simbridge.cli.main import main

raise SystemExit(main())
