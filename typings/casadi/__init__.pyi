# casadi for the type checker: every name is Any. CasADi's bundled stubs are SWIG-generated and
# partial (no __version__; SX and MX overloads that reject the SX-or-MX expressions slipopt's
# problems are built from; options dicts narrower than the code generator takes), so slipopt
# takes casadi as an untyped library, as it is to its users.
from typing import Any

def __getattr__(name: str) -> Any: ...
