site_name: AUV testbed
site_description: A MuJoCo testbed for underwater-vehicle control (REMUS 100, Prestero's 6-DOF hydrodynamics)
docs_dir: docs
site_dir: build/site
strict: true
theme:
  name: material
  font: false  # no web fonts: the site reads offline
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  # docs/reference/remus100.md includes models/remus100/README.md (one source for both)
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 2
            members_order: source
            filters: ["!^_"]
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
nav:
  - Home: index.md
  - Guide:
      - First run: guide/first_run.md
      - Your own controller: guide/controller.md
      - Your own vehicle: guide/vehicle.md
      - Sweeps and clusters: guide/sweeps.md
      - Learning-based control: guide/learning.md
      - Tuning a controller: guide/tuning.md
      - Rerun recordings: rerun.md
      - Headless rendering: rendering.md
      - Development and packaging: guide/development.md
  - Reference:
      - Command line: reference/cli.md
      - Scenario keys: reference/scenarios.md
      - Output columns: outputs.md
      - Controllers' settings: controllers.md
      - The vehicle model: reference/remus100.md
      - Architecture: architecture.md
      - Python API:
          - auv_env.core: reference/api/core.md
          - auv_env.sim: reference/api/sim.md
          - auv_env.plants: reference/api/plants.md
          - auv_env.task: reference/api/task.md
          - controllers: reference/api/controllers.md
          - auv_env.loop: reference/api/loop.md
          - auv_env.scenario: reference/api/scenario.md
          - auv_env.views: reference/api/views.md
          - auv_env.runs: reference/api/runs.md
          - auv_env.envs: reference/api/envs.md
          - auv_env.analysis: reference/api/analysis.md
          - auv_env.cli: reference/api/cli.md
  - Results:
      - At a glance: results/index.md
      - The paper reproduced:
          - paper_results.md
          - Metrics (generated): paper/metrics.md
          - Metrics with the fin limit (generated): paper/metrics_fin_limited.md
      - The assumption study:
          - assumptions.md
          - Results (generated): assumptions/results.md
          - "Report: case 1": assumptions/reports/case1/assumptions.md
          - "Report: case 2": assumptions/reports/case2/assumptions.md
          - "Report: case 3": assumptions/reports/case3/assumptions.md
          - "Report: atsmc_ndo_sat on case 3": assumptions/reports/sat_case3/assumptions.md
      - The bound and the NMPC: bound.md
      - The leaderboard: leaderboard.md
      - Evidence that the physics is right: results/evidence.md
      - "The sea: waves, sea states, buoyancy": sea.md
      - Benchmarks: benchmarks.md
      - The physics step: physics_step.md
      - "Integrators: accuracy against cost": results/integrators.md
      - A single run's speed: single_run.md
