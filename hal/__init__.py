"""The hardware abstraction: interfaces, backends, wire protocols, emulators and simulated worlds.

`RIG_KINDS` (the bench's `--hal`, `hal.rig.KINDS`) lives here, light, for the command-line parser."""

RIG_KINDS = ("sim", "can-virtual", "serial-pty")
