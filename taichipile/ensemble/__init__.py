"""Ensembles: campaigns of piles on dask.distributed, resume, and streaming aggregation.

>>> from taichipile import ensemble as ens
>>> camp = ens.Campaign.from_cli(["mu=0.1,1", "n=20"], seeds=4)
>>> len(camp.tasks())
8
>>> res = ens.run_campaign(camp, "campaigns/demo")    # doctest: +SKIP
>>> rep = ens.aggregate("campaigns/demo")             # doctest: +SKIP
>>> pt = ens.Summary(rep.summary).select(mu=1.0)[0]   # doctest: +SKIP
>>> pt.mean("base_pressure"), pt.sem("base_pressure")  # doctest: +SKIP

Modules: :mod:`.campaign` (grids, seeds, names, validation), :mod:`.index` (the
campaign directory), :mod:`.run` (dask execution), :mod:`.accumulate` (Welford/Chan),
:mod:`.measures` (per-pile quantities), :mod:`.aggregate` (the HDF5 summary).
Importing this package imports neither dask nor Taichi.
"""

from __future__ import annotations

from .accumulate import Accumulator
from .aggregate import AggregateReport, PointSummary, Summary, SummaryError, aggregate
from .campaign import Campaign, CampaignError, Task, known_parameters, point_name, task_name
from .index import CampaignDirError, CampaignLock, Index, TaskRecord, recording_state
from .measures import MEASURES_ID, MeasureError, pile_measures
from .run import Progress, RunResult, SchedulerUnreachable, connect, run_campaign, run_pile

__all__ = [
    "MEASURES_ID",
    "Accumulator",
    "AggregateReport",
    "Campaign",
    "CampaignDirError",
    "CampaignError",
    "CampaignLock",
    "Index",
    "MeasureError",
    "PointSummary",
    "Progress",
    "RunResult",
    "SchedulerUnreachable",
    "Summary",
    "SummaryError",
    "Task",
    "TaskRecord",
    "aggregate",
    "connect",
    "known_parameters",
    "pile_measures",
    "point_name",
    "recording_state",
    "run_campaign",
    "run_pile",
    "task_name",
]
