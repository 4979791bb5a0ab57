"""The evaluation log of a search: which search an evaluation belongs to, the records a
resumed search replays (a damaged or foreign log refused with the remedy), and the claim of a
log by the rule every kept work follows (`claim_log`)."""

from __future__ import annotations

import json
from pathlib import Path

from geardyn.io.outdir import fingerprint, in_use_error, write_text
from geardyn.model.system import GearBearingSystem
from geardyn.studies.calibrate.route_scoring import RouteSettings
from geardyn.studies.calibrate.sweep_scoring import Settings


def search_of(base: GearBearingSystem, settings: Settings | RouteSettings) -> tuple[str, dict]:
    """What a logged evaluation belongs to, and the settings it depends on: a fingerprint of the
    objective, the base system, those settings and the geardyn version (`outdir.fingerprint`).
    A log is replayed only into the search that wrote it: another version's or another
    system's values would stand in for this one's."""
    if isinstance(settings, RouteSettings):
        method, depends = "route", _evaluation_settings(settings.model_dump())
    else:  # the sweep search's candidates depend on its budget (the mutations narrow with it)
        method, depends = "sweep", settings.model_dump()
    return fingerprint("calibrate", method, base.model_dump_json(), depends), depends


def logged_evaluations(
    log: str | Path | None, base: GearBearingSystem, settings: Settings | RouteSettings
) -> list[dict]:
    """The evaluations of `log`, all of which must belong to this search (else ValueError naming
    the settings that differ and the remedy): a search never appends to another one's log."""
    log = Path(log) if log else None
    if not (log and log.is_file()):
        return []
    search, settings = search_of(base, settings)
    records = log_records(log)
    other = next((r for r in records if r.get("search") != search), None)
    if other is not None:
        theirs = other.get("settings") or {}
        differ = [f"{k} {theirs[k]} there, {v} here" for k, v in settings.items() if theirs.get(k, v) != v]
        why = "; ".join(differ) or "another config or geardyn version"
        raise ValueError(
            f"{log} holds the evaluations of another search ({why}): overwrite=True (--overwrite) "
            "discards that search, or give another --out to start this one there"
        )
    return records


#: The result of a finished search, beside its log in the search's --out.
BEST_FILE = "best.json"


def claim_log(
    log: str | Path,
    base: GearBearingSystem,
    settings: Settings | RouteSettings,
    resume=False,
    overwrite=False,
) -> None:
    """Claim the evaluation log of a search for this one, by the rule every kept work follows
    (a sweep's checkpoint, a map's store; `outdir.in_use_error`): the log of a finished search
    (its BEST_FILE beside it counts the log's evaluations) is a finished result, replaced by a
    new search (`resume` continues it if it is this search's: a larger budget extends it); an
    interrupted search's log is continued with `resume` (this search's only), discarded with
    `overwrite`, else refused: neither silent reuse nor silent loss."""
    if resume and overwrite:
        raise ValueError("resume=True continues a search's log and overwrite=True discards it: give one")
    log = Path(log)
    if not log.is_file():
        return
    if overwrite:
        log.unlink()
        return
    records = log_records(log)  # a damaged log: refused, naming it and the remedy
    search, _ = search_of(base, settings)
    same = all(r.get("search") == search for r in records)
    if same and resume:
        return
    if not records or (_finished(log, records) and not resume):
        log.unlink()
        return
    if not same:
        logged_evaluations(log, base, settings)  # refused, naming the settings that differ
    raise in_use_error(log, "search log", same=same, resume=resume)


def _finished(log: Path, records: list[dict]) -> bool:
    """Whether the search of `records` ended: its result beside the log names it and counts
    them all (an interrupted rerun appends to the log, the earlier result stays)."""
    try:
        result = json.loads((log.parent / BEST_FILE).read_text())
        return result["best"]["search"] == records[-1].get("search") and result["evaluations"] == len(records)
    except (OSError, ValueError, KeyError, TypeError):
        return False


def log_records(log: Path | None) -> list[dict]:
    """The evaluations in a search's log (none if there is no log). A last line cut short is an
    append the interrupted run did not finish: left out (that evaluation is made again); any
    other line that is not a JSON record is a damaged log, refused with the remedy."""
    if not log or not log.is_file():
        return []
    remedy = "remove it to start the search anew, or write elsewhere (--out)"
    try:
        text = log.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{log}: the evaluation log cannot be read ({exc}): {remedy}") from None
    lines = text.splitlines()
    records = []
    for k, line in enumerate(lines):
        try:
            rec = json.loads(line)
        except ValueError:
            rec = None
        if isinstance(rec, dict):
            records.append(rec)
        elif k < len(lines) - 1:
            raise ValueError(f"{log} is damaged (line {k + 1} is not a JSON record): {remedy}")
    if text and (len(records) < len(lines) or not text.endswith("\n")):
        # the next append starts on a line of its own
        write_text(log, "".join(line + "\n" for line in lines[: len(records)]), checkpoint=True)
    return records


#: Route settings added after logs were written: at their defaults they are left out of what an
#: evaluation depends on, so that those logs still belong to the search that wrote them.
_LATER_SETTINGS = {k: RouteSettings.model_fields[k].default for k in ("bounds", "fold")}


def _evaluation_settings(settings: dict) -> dict:
    """What an evaluation depends on: the settings but the budget (which only stops the search,
    whose path is the same up to there: a longer run extends a shorter one's log)."""
    return {
        k: v
        for k, v in settings.items()
        if k != "budget" and not (k in _LATER_SETTINGS and v == _LATER_SETTINGS[k])
    }
