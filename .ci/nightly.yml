# A working example of the nightly regression as a CI workflow (GitHub Actions syntax; copy
# it to .github/workflows/ to enable it). The accepted baselines and the MLflow store live
# in a cache keyed by branch, so each night compares with the runs accepted before it; a
# regression fails the job (`harness nightly` exits 1), so does a night too weak to tell
# (UNDERPOWERED, exit 3), and its report is an artifact.
name: nightly-regression
on:
  schedule:
    - cron: "0 2 * * *"
  workflow_dispatch:
    inputs:
      accept:
        description: "make tonight's runs the accepted baselines"
        default: "false"
jobs:
  nightly:
    runs-on: ubuntu-latest
    timeout-minutes: 60
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - name: Baselines and store from earlier nights
        uses: actions/cache@v4
        with:
          path: nightly-store
          key: nightly-${{ github.ref_name }}-${{ github.run_id }}
          restore-keys: nightly-${{ github.ref_name }}-
      - name: Install (the README's set-up)
        run: make install
      - name: Nightly regression
        run: harness nightly output_dir=nightly-store accept=${{ inputs.accept || 'false' }}
      - name: Report
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: nightly-report
          path: nightly-store/nightly/
