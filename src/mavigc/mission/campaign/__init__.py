"""Monte Carlo campaigns: many runs of dispersed scenarios, locally or on a Dask cluster.

`mav-igc campaign CAMPAIGN.toml` (docs/campaigns.md has the format and the outputs):

    campaign.toml --load_campaign--> Campaign --plan--> RunSpec per run (values from
    (seed, run index) alone) --execute (local helpers | Dask)--> one row per run,
    appended to runs.jsonl --report--> table.csv, summary.json, summary.md, plots

| module | what |
|---|---|
| `spec.py` | the campaign format: `load_campaign`, distributions, `Campaign.plan()` |
| `plantscale.py` | plant parameter scalings and control effectiveness on the deviation from trim |
| `worker.py` | one run in process (`run_task` -> row), the helper subprocess that isolates runs |
| `execute.py` | the local pool and the Dask backend, results file, resume, progress |
| `report.py` | table, summary (Wilson interval, percentiles), summary.md |
| `plots.py` | trajectory overlay, success rate against a variable, cross-track CDF |
| `cli.py` | `mav-igc campaign` |
"""

from mavigc.mission.campaign.spec import Campaign, CampaignError, load_campaign

__all__ = ["Campaign", "CampaignError", "load_campaign"]
