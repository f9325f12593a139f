# Table of contents. Add a chapter by appending a line `- file: NN_name` (the notebook
# notebooks/NN_name.ipynb, without extension) to `chapters:`. The build appends the
# reproduction report page at the end by itself.
format: jb-book
root: intro
chapters:
- file: 01_models
- file: 02_identification
- file: 03_observability
- file: 04_ukf
- file: 05_sparsity_sweep
- file: 06_noise_sweep
- file: 07_parameter_change
- file: 08_microgrid
