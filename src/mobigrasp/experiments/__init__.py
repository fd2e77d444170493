"""The experiment protocols (the thesis' grasp table and the same protocol with YCB objects),
their tables and charts. They run the pipeline on simulated cells."""

from mobigrasp.experiments.fetch import (
    FetchConfig,
    FetchTrial,
    fetch_trials,
    run_fetch_trial,
    standoff_pose,
    summarise_fetch,
)
from mobigrasp.experiments.report import markdown_table, write_chart, write_report
from mobigrasp.experiments.thesis_table import (
    CONDITIONS,
    THESIS_REAL_ROBOT,
    THESIS_ROWS,
    YCB_ROWS,
    ExperimentConfig,
    TrialSpec,
    experiment_conditions,
    run_trial,
    sensor_agreement,
    summarise,
    trial_scene,
    trial_specs,
)

__all__ = [
    "CONDITIONS",
    "THESIS_REAL_ROBOT",
    "THESIS_ROWS",
    "YCB_ROWS",
    "ExperimentConfig",
    "FetchConfig",
    "FetchTrial",
    "TrialSpec",
    "experiment_conditions",
    "fetch_trials",
    "markdown_table",
    "run_fetch_trial",
    "run_trial",
    "sensor_agreement",
    "standoff_pose",
    "summarise",
    "summarise_fetch",
    "trial_scene",
    "trial_specs",
    "write_chart",
    "write_report",
]
