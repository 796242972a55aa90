# Nightly SLAM regression: run experiments/nightly.yaml, compare every (system, dataset) arm with the stored
# baseline 'main' (bands from the baseline's spread over repeats, see docs/experiments.md), publish JUnit XML,
# publish tonight's report and the history page of every night, and fail the job on a regression (`harness
# nightly` exits 1).
#
# The results database (runs.sqlite with the runs and the baselines) must survive between nights: it is kept in
# the actions cache here; on a self-hosted runner point --root at a persistent directory instead.
# Create or refresh the baseline with the manual trigger and update_baseline=true.
name: nightly-regression

on:
  schedule:
    - cron: "17 2 * * *"  # 02:17 UTC every night
  workflow_dispatch:
    inputs:
      update_baseline:
        description: "Save tonight's runs as the new baseline"
        type: boolean
        default: false

concurrency:
  group: nightly-regression
  cancel-in-progress: false

jobs:
  nightly:
    runs-on: ubuntu-latest
    timeout-minutes: 60
    env:
      HARNESS_CACHE: ${{ github.workspace }}/.harness-cache
      NIGHTLY_ROOT: ${{ github.workspace }}/.nightly
    steps:
      - uses: actions/checkout@v4

      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"

      - name: Install the harness
        run: |
          python -m pip install --upgrade pip
          pip install -e ".[orbslam3,dist,viz,test]"

      - name: Restore the results database and generated data
        uses: actions/cache/restore@v4
        with:
          path: |
            .nightly/runs.sqlite
            .harness-cache
          key: nightly-db-${{ github.run_id }}
          restore-keys: nightly-db-

      - name: Run the suite and compare with the baseline
        run: |
          UPDATE=""
          if [ "${{ inputs.update_baseline }}" = "true" ]; then UPDATE="--update-baseline"; fi
          harness nightly experiments/nightly.yaml --baseline main $UPDATE \
            --root "$NIGHTLY_ROOT" --junit nightly-junit.xml --workers 2 --quiet

      - name: Save the results database
        if: always()
        uses: actions/cache/save@v4
        with:
          path: |
            .nightly/runs.sqlite
            .harness-cache
          key: nightly-db-${{ github.run_id }}

      - name: Publish JUnit results
        if: always()
        uses: mikepenz/action-junit-report@v4
        with:
          report_paths: nightly-junit.xml
          check_name: nightly regression

      - uses: actions/upload-artifact@v4
        if: always()
        with:
          name: nightly-report
          # `harness nightly` wrote tonight's report (NIGHT/report/) and the history of every night (history/),
          # whose links to the reports are relative: both are uploaded under their common folder
          path: |
            nightly-junit.xml
            .nightly/history/
            .nightly/*/report/
