name: ci
on: [push, pull_request]
jobs:
  test:
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - uses: dtolnay/rust-toolchain@stable
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      # The tests, then the gate (as .ci/run does locally).
      - run: bash .ci/run
      # The gate's page (logs/gate-report/index.html) with the recordings of
      # the scenarios that regressed or failed and their baselines beside it.
      - uses: actions/upload-artifact@v4
        id: report
        if: always()
        with:
          name: gate-report
          path: |
            logs/gate-report/
            logs/gate.md
            logs/gate.xml
          if-no-files-found: ignore
      - name: gate summary
        if: always()
        run: |
          if [ -f logs/gate.md ]; then cat logs/gate.md >> "$GITHUB_STEP_SUMMARY"; fi
          if [ -n "${{ steps.report.outputs.artifact-url }}" ]; then
            echo "" >> "$GITHUB_STEP_SUMMARY"
            echo "[The gate's report: traces, differences and verdicts of every scenario](${{ steps.report.outputs.artifact-url }})" >> "$GITHUB_STEP_SUMMARY"
          fi
