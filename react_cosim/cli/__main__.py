"""``python -m react_cosim.cli``: the ``react-cosim`` command (used to spawn participant processes)."""
import sys

from react_cosim.cli import main

sys.exit(main())
