"""REACT co-simulation: libsumo + Zenoh closed loop for V2X hazard alerts and on-board planners.

Subpackages by role, from the bottom layer up (``docs/architecture.md`` has the whole picture):

* ``world``: geometry, lane paths, the SUMO network and buildings parser, seeded random streams (pure);
* ``scenario``: scenario schema, the frozen settings of every concern with their defaults, the strict loader (pure);
* ``wire``: messages and named rows, Zenoh keys, DENM codec, signing, the Zenoh session and the participant loop;
* ``report``: results files, run metrics and statistics, offline trajectory metrics (pure);
* ``sim``: the sim host process (the SUMO adapter, host loop, observations, crash engine, channel, attackers);
* ``orchestrate``: the composition root (``compose_episode``, ``run(RunOptions)``; wires the sim to in-process,
  spawned or joined participants; the planner service's lifecycle);
* ``learn``: data sets, training and offline evaluation of the VLM planner;
* ``cli``: the ``react-cosim`` command.

The ego role (``react_cosim.vehicle``) and the roadside unit (``react_cosim.rsu``) keep their
top-level folders ``vehicle/`` and ``rsu/`` in the checkout; an install puts them inside this
package (``package-dir`` in pyproject.toml). When this package is imported from a checkout (its
folder has no ``vehicle/`` but the checkout has), the checkout is searched too, so that
``python -m react_cosim.cli`` from the checkout works with any install, editable or not.
"""
from pathlib import Path as _Path

__version__ = "0.4.0"  # CHANGELOG.md; pyproject.toml reads it

_HERE = _Path(__file__).resolve().parent
if not (_HERE / "vehicle").is_dir() and (_HERE.parent / "vehicle" / "__init__.py").is_file():
    __path__.append(str(_HERE.parent))  # a checkout: react_cosim.vehicle and react_cosim.rsu beside it
