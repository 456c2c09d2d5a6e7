"""`python -m tensegrity_roll.onboard` is the `tensegrity` command."""

from tensegrity_roll.onboard.app.console import main

raise SystemExit(main())
