"""slipopt's problem data (terrains, studies, scenarios): TOML files shipped with the package
as ``slipopt.problems``, so that a name resolves from any folder."""
