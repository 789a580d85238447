"""Helpers shared by every test folder:

- `paths`: where the checkout's files are;
- `runner`: the one way to run `python -m vkvol` and `vkvol-runner` (a timeout that kills the
  process group) and to render a job, every render checking the contracts (events, manifest,
  silent validation layers);
- `oracle`: pixel rays, chords and closed forms independent of the code under test;
- `images`: EXR and PNG in and out, and the one image-plausibility check;
- `jobs`, `scenes`, `luts`: hand-written jobs, raw scenes with their problems, the contract's LUT;
- `gallery`, `sweep_summary`, `volumes`: the gallery's rows, a sweep of real frames for the
  report tests, and OpenVDB files.
"""
