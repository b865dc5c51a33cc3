# `pip install -e ".[dev]" && pre-commit install`: ruff (with the numpydoc rules) and mypy on every commit,
# the same checks, at the same versions, as .ci/run.
repos:
  - repo: https://github.com/pre-commit/pre-commit-hooks
    rev: v5.0.0
    hooks:
      - id: check-toml
      - id: check-yaml
      - id: end-of-file-fixer
        exclude: ^sample_data/
      - id: trailing-whitespace
        exclude: ^sample_data/
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.8
    hooks:
      - id: ruff-check
        args: [--fix]
      - id: ruff-format
  - repo: local
    hooks:
      # mypy needs the package's imports (numpy, matplotlib) and its name mapping: the project's own script
      # in the project's environment, not an isolated hook environment.
      - id: mypy
        name: mypy
        entry: .ci/typecheck
        language: system
        types: [python]
        pass_filenames: false
