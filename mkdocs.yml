# The docs as a site: the pages of docs/ in README's reading order and an API
# reference generated from the docstrings (docs/api.md). `make docs` builds it
# into site/; tests/test_docs.py builds it in strict mode, so a broken
# reference fails the tests.
site_name: todirl
docs_dir: docs
site_dir: site
theme: mkdocs
strict: true
nav:
  - semantics.md
  - task-language.md
  - syntax-compatibility.md
  - look.md
  - mdps.md
  - environments.md
  - engine.md
  - reward-models.md
  - transfer.md
  - experiments.md
  - gridworld.md
  - runtime.md
  - inference.md
  - CONTRACTS.md
  - api.md
plugins:
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
