"""``python -m companion`` runs the companion command line."""

from companion.cli import main

raise SystemExit(main())
