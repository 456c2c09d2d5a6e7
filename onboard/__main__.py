"""`python -m tensegrity_roll.onboard` is the `tensegrity` command."""

from tensegrity_roll.onboard.app.cli import main

raise SystemExit(main())
