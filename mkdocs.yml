# The documentation site: `mkdocs serve` to browse it, `mkdocs build --strict` (CI) to check it.
site_name: qlap
site_description: QuickLAP from the command line — learning a robot's reward from physical corrections and language
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - search.highlight
    - content.code.copy
  palette:
    - scheme: default
      toggle:
        icon: material/brightness-7
        name: Dark mode
    - scheme: slate
      toggle:
        icon: material/brightness-4
        name: Light mode

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.betterem:
      smart_enable: all
  - pymdownx.highlight
  - pymdownx.superfences

hooks:
  - docs_hooks/table_pipes.py

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Commands: commands.md
  - Language models:
      - Language backends: backends.md
      - Local models: local-models.md
      - What can go wrong: reliability.md
  - Experiments:
      - Learning rules: rules.md
      - Simulated people: humans.md
      - Metrics: metrics.md
      - Parameter sweeps: sweeps.md
      - Replicates, utterance sets, leak-free tuning, sensitivity: experiments.md
      - How sure a table is (statistics): statistics.md
      - Ray clusters: ray.md
      - A 100 000-episode sweep: scale.md
      - Scenario files: scenarios.md
  - Results:
      - Driving and robustness: results.md
      - Manipulation (robosuite): robosuite.md
      - Performance: performance.md
      - Paper vs the authors' code: paper-vs-code.md
  - A person in the loop: person-in-the-loop.md
  - Extending qlap:
      - Writing a plugin: plugins.md
      - Writing a domain: domains.md
      - How qlap is built: architecture.md
  - Development: development.md
