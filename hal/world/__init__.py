"""The simulated worlds: quasi-static (`quasi_static`) and dynamic (MuJoCo, `dynamic`), chosen by
name through `factory.make_world`. `WORLDS` lives here, light, for the command-line parsers."""

WORLDS = ("quasi-static", "dynamic")
