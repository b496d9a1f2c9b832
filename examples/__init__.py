"""slipopt's examples: scripted experiments, run as ``python examples/NAME.py``. The folder also
installs as ``slipopt.examples``, so that ``slipopt demo`` runs ``demo.py`` from any folder."""
