# pre-commit install  (once per clone); then ruff and the fast tier run before each commit.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff
        entry: .venv/bin/ruff check
        language: system
        types: [python]
      - id: test-fast
        name: fast test tier (make test-fast)
        entry: make test-fast
        language: system
        pass_filenames: false
        types: [python]
