# An example GitHub Actions workflow: a game's shaders (and their vkvol test cases) validated on
# lavapipe on every push and pull request, compile errors annotated on the pull request's lines,
# JUnit for the test view, and the review page uploaded when anything fails.
# Copy it to .github/workflows/ in the game's repository; `shaders` is its shader tree.
name: shaders

on: [push, pull_request]

jobs:
  validate:
    runs-on: ubuntu-latest
    container: debian:12           # vkvol's platform; root, so its setup installs packages
    steps:
      - name: Tools the checkout needs
        run: apt-get update -qq && apt-get install -y -qq git make ca-certificates

      - uses: actions/checkout@v4
        with:
          path: game

      - uses: actions/checkout@v4
        with:
          repository: your-studio/vkvol
          path: vkvol

      - name: Install vkvol (Debian packages, its virtualenv, the runner)
        run: make -C vkvol build

      - uses: actions/cache@v4     # the SPIR-V cache and the budget history
        with:
          path: ~/.cache/vkvol
          key: vkvol-${{ github.sha }}
          restore-keys: vkvol-

      - name: Validate the shaders and their test cases
        working-directory: game
        run: >-
          ../vkvol/.venv/bin/vkvol validate shaders --format github
          --junit out/validate.xml --json out/validate.json --out out/review

      - uses: actions/upload-artifact@v4
        if: always()
        with:
          name: vkvol-validate
          path: game/out
