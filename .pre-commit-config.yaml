# pre-commit install   (then before each commit: the linter and the type checker, as the suite
# runs them; both come from the [test] extra: pip install -e '.[test]')
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: ruff check
        language: system
        types: [python]
      - id: mypy
        name: mypy (the package, as configured in pyproject.toml)
        entry: mypy
        language: system
        pass_filenames: false
        types: [python]
