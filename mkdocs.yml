# The documentation site: `.venv/bin/mkdocs build --strict` (or `serve`); tests/test_docs.py
# builds it too, runs the pages' Python examples and parses their `mg ...` command lines.
site_name: mg
site_description: Robot motion-generation environments with structured policies (CEP, ImitationFlows, SE(3) diffusion grasps)
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            docstring_options:
              # the docstrings group parameters ("particles, steps, method: ...") and name
              # types in prose; griffe's Google parser would warn about both
              warn_unknown_params: false
              warn_missing_types: false
              warnings: false
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_symbol_type_heading: true
            members_order: source
            heading_level: 2
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true
            filters: ["!^_"]

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.superfences

nav:
  - Home: index.md
  - Installation: installation.md
  - Quickstart: quickstart.md
  - The mg command: commands.md
  - Environments:
      - envs/index.md
      - mg/CageReach-v0: envs/cage_reach.md
      - mg/S2VectorField-v0: envs/s2_field.md
      - mg/SE2Peg-v0: envs/se2_peg.md
      - mg/SE3Pour-v0: envs/se3_pour.md
      - mg/PuckHit-v0: envs/puck_hit.md
      - mg/GraspMug-v0: envs/grasp_mug.md
      - mg/PickClutter-v0: envs/pick_clutter.md
  - Structured-policy wrappers:
      - wrappers/index.md
      - CEPAction: wrappers/cep_action.md
      - CEPVelocity: wrappers/cep_velocity.md
      - DirectOSC: wrappers/direct_osc.md
      - ResidualOSC: wrappers/residual_osc.md
      - IFlowGoal: wrappers/iflow_goal.md
      - GraspCost: wrappers/grasp_cost.md
  - Policy families:
      - policies/index.md
      - Composable Energy Policies: policies/cep.md
      - RMP and APF baselines: policies/baselines.md
      - Stable vector fields (iFlow): policies/iflow.md
      - SE(3) diffusion grasps: policies/grasp.md
      - Joint grasp and motion: policies/pick.md
  - Guides:
      - Training an agent: guides/training.md
      - Fitting a field to your demonstrations: guides/demonstrations.md
      - Adding a task: guides/adding-a-task.md
      - Adding a wrapper: guides/adding-a-wrapper.md
      - Adding an experiment: guides/adding-an-experiment.md
  - Results:
      - results/index.md
      - Reaching through clutter (cage): results/cage.md
      - LASA on S² (lasa-s2): results/lasa-s2.md
      - Planar LASA (lasa-2d): results/lasa-2d.md
      - SE(2) peg-in-hole (peg): results/peg.md
      - SE(3) pouring (pour): results/pour.md
      - Real demonstrations (demos): results/demos.md
      - Puck hitting (puck-rl): results/puck-rl.md
      - Agents learning through structured policies (rl): results/rl.md
      - Grasping mugs (grasp): results/grasp.md
      - Picking amidst clutter (pick): results/pick.md
      - CEP timing (bench cep): results/bench-cep.md
      - Simulation speed (bench env): results/bench-env.md
      - Training throughput (bench train): results/bench-train.md
      - Field query speed (bench iflow): results/bench-iflow.md
      - Design choices and their measurements: results/design_choices.md
  - API reference:
      - Tasks and errors (mg_envs): api/mg_envs.md
      - Lie groups (mg_envs.lie): api/lie.md
      - Wrappers and policies (mg_policies): api/mg_policies.md
      - Commands and runner (training): api/training.md
