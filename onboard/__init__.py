"""The onboard package: what runs on the robot's own computer.

BLAS threads are pinned to one here, before numpy is first imported through this package: the
solver's matrices are small (at most a few hundred unknowns), where a second BLAS thread only
adds synchronisation, and on a loaded machine or the robot's few cores it made a 60-rod solve
three times slower. A value already set in the environment wins (e.g. `OPENBLAS_NUM_THREADS=2`);
numpy imported before this package keeps its own setting.
"""

import os

for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")
