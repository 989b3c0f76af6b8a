"""Response bodies of the study API."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import BaseModel, Field, field_serializer

from server.schemas import iso_utc

STUDY_ID_DESCRIPTION = "study id: 16 characters of lowercase base32 (a-z, 2-7), random"


class Progress(BaseModel):
    """How far a study is."""

    done: int = Field(ge=0, description="members finished (stored)")
    total: int = Field(ge=0, description="members the study runs")
    failed: int = Field(ge=0, description="members whose run was refused (a row with its "
                                          "reason)")


class StudyResponse(BaseModel):
    """A study: its state, progress and (when done) its answer."""

    id: str = Field(description=STUDY_ID_DESCRIPTION)
    kind: str = Field(description="sweep | robustness | tune")
    status: str = Field(description="queued | running | done | cancelled | failed | "
                                    "interrupted")
    progress: Progress = Field(description="members done, total and failed")
    elapsed_s: float = Field(ge=0, description="time spent running [s]")
    eta_s: float | None = Field(description="estimated time to finish [s]; null when not "
                                            "running or not yet known")
    created_at: datetime = Field(description="when the study was posted (UTC)")
    updated_at: datetime = Field(description="its last change (UTC)")
    best: dict[str, Any] | None = Field(
        default=None, description="the feasible design with the best objective: trial, "
        "run_id and share_url of its stored run, parameters by path, metrics by name, "
        "objectives (a robust tune: robust, the worst violations over its draws)")
    pareto: list[dict[str, Any]] | None = Field(
        default=None, description="multi-objective: the feasible non-dominated designs, each "
                                  "like best")
    feasible: int | None = Field(default=None, description="candidates (a robustness study: "
                                 "members) meeting every constraint")
    summary: dict[str, dict[str, float | int | None]] = Field(
        default_factory=dict, description="per metric (registry name): mean, p5, p50, p95, "
        "worst, count, missing over the members that ran")
    violations: dict[str, float] = Field(
        default_factory=dict, description="probability of each violation: tipover, "
        "voltage_limit, diverged, failed, each constraint, any_constraint")
    sensitivity: dict[str, dict[str, Any]] | None = Field(
        default=None, description="robustness: per metric, the standardized regression "
        "coefficients (src, r2), SALib RBD-FAST first-order indices (s1, s1_conf) and the "
        "ranking of the uncertain parameters, most influential first")
    base_run: dict[str, str] | None = Field(default=None, description="robustness: the "
                                            "stored run of the base design")
    error: str | None = Field(default=None, description="why it failed or was interrupted")
    spec: dict[str, Any] = Field(description="the spec as posted")
    share_url: str = Field(description="the study's page, /s/{id}")
    members_url: str = Field(description="its member table as CSV")

    @field_serializer("created_at", "updated_at")
    def _times(self, moment: datetime) -> str:
        return iso_utc(moment)


class StudyPage(BaseModel):
    """One page of the study listing, newest first."""

    items: list[StudyResponse] = Field(description="at most `limit` studies, newest first")
    next_before: str | None = Field(description="pass as `before` for the next (older) page")
