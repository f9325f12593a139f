"""The reproduction page and the pages' words on this build: the report built from the
promoted records (:func:`write_report_page`), the sentence on the build's settings
(:func:`build_mode_note`), the MyST substitutions the pages read
(:func:`claims_substitutions`, :func:`settings_substitutions`,
:func:`write_substitutions`) and the warning for a chapter that recorded none of its
claims (:func:`unrecorded_claims`)."""
from __future__ import annotations

import html as html_lib
import json
import re
from pathlib import Path

import yaml

from ..cache import cache_files, cached_manifest, chapter_records
from ..provenance import render_markdown as provenance_markdown, summary_line
from .contents import REPORT_PAGE, Paths

REPORT_MARKER = "<!-- pvdse:report -->"


def notebook_title(path) -> str:
    """The first markdown heading of a notebook (its page title), or its name."""
    nb = json.loads(Path(path).read_text(encoding="utf-8"))
    for cell in nb.get("cells", []):
        if cell.get("cell_type") != "markdown":
            continue
        for line in "".join(cell.get("source", "")).splitlines():
            if line.startswith("# "):
                return line[2:].strip()
    return Path(path).stem


def build_mode_note(provenances: dict) -> str:
    """One sentence saying with which settings the chapters of this build ran.

    ``provenances`` maps each executed chapter to its provenance; "the paper's settings"
    is said only when every chapter ran with every parameter at its default.
    """
    if not provenances:
        return "No chapter has been executed for this build yet."
    unknown = sorted(n for n, p in provenances.items() if not p)
    changed = {n: list(p.get("changed") or []) for n, p in provenances.items() if p}
    if not unknown and not any(changed.values()):
        return ("This build ran every chapter at the paper's settings (every parameter at "
                "its default, `fast = False`).")
    quick = {n for n, c in changed.items()
             if c == ["fast"] and provenances[n]["parameters"].get("fast") is True}
    if not unknown and quick == set(changed):
        return ("**This build is a quick one** (`fast = True` in every chapter: shorter "
                "horizons, fewer seeds), so some values differ from the paper-settings "
                "build (`python -m pvdse_helpers build`).")
    parts = []
    for n, c in changed.items():
        if c:
            params = provenances[n]["parameters"]
            parts.append(f"`{n}` (" + ", ".join(f"`{k} = {params.get(k)!r}`" for k in c) + ")")
    text = "**Not every chapter ran at the paper's settings.**"
    if parts:
        text += " Changed from the defaults: " + "; ".join(parts) + "."
    if unknown:
        text += " No provenance for " + ", ".join(f"`{n}`" for n in unknown) + "."
    return text


def claim_anchors(path) -> list:
    """The claim ids whose row in a claims table of an executed notebook carries its
    anchor (the ``data-claim`` attribute :func:`pvdse_helpers.claimdata.recorder.anchor_rows`
    writes into a table's HTML), in page order, each once."""
    nb = json.loads(Path(path).read_text(encoding="utf-8"))
    out = []
    for cell in nb.get("cells", []):
        for o in cell.get("outputs", []) if cell.get("cell_type") == "code" else []:
            text = o.get("data", {}).get("text/html", "")
            text = "".join(text) if isinstance(text, list) else str(text)
            out += [html_lib.unescape(c) for c in re.findall(r'<tr[^>]*\sdata-claim="([^"]*)"', text)]
    return list(dict.fromkeys(out))


def unrecorded_claims(paths: Paths, names) -> list:
    """Warnings for chapters among ``names`` whose promoted records hold none of the
    claims the ledger assigns to them (a chapter that stopped recording)."""
    from .. import paper as claims  # 2.8 s (python -X importtime), which --help needs not

    owned = {}
    for c in claims.load_ledger(paths.ledger):
        owned.setdefault(c["notebook"], set()).add(c["id"])
    out = []
    for name in names:
        mine = owned.get(name, set())
        got = {r.get("id") for r in chapter_records(paths, name)}
        if mine and not mine & got:
            out.append(f"{name} recorded none of its {len(mine)} claims of the ledger "
                       f"({cache_files(name, paths)[1]}): they show as not reproduced")
    return out


def claims_substitutions(table) -> dict:
    """The counts of claims the pages may state, as MyST substitutions:
    ``claims_total`` and ``claims_<status>`` (``-`` as ``_``) over the paper's claims,
    ``extension_total`` and ``extension_<status>`` over the results that extend it,
    ``claims_robust``, ``claims_fragile`` and ``claims_not_assessed`` (and the same with
    ``extension_``): how many recorded verdicts hold under every seed and alternative
    their chapter runs, how many are fragile, how many carry no such evidence
    (:func:`pvdse_helpers.paper.robustness_counts`), and ``claims_left_text``, the
    intro's words on the claims not yet reproduced."""
    from .. import paper as claims  # 2.8 s (python -X importtime), which --help needs not

    ext = claims.is_extension(table)
    out = {}
    for prefix, sub in (("claims", table[~ext]), ("extension", table[ext])):
        out[f"{prefix}_total"] = str(len(sub))
        out.update({f"{prefix}_{s.replace('-', '_')}": str(n)
                    for s, n in claims.status_counts(sub).items()})
        out.update({f"{prefix}_{k.replace(' ', '_')}": str(n)
                    for k, n in claims.robustness_counts(sub).items()})
    # the sentence's end on what is left, which reads badly as "has 0 not yet reproduced"
    left = int(out.get("claims_not_reproduced_yet", "0"))
    out["claims_left_text"] = ("leaves none unreproduced" if left == 0 else
                               f"has {left} not yet reproduced")
    return out


def write_report_page(paths: Paths, dest: Path, notebooks=None, executed=None, cached=None):
    """Write the reproduction page: ``book/reproduction.md`` with the report in place of
    its marker (or a default heading).

    The report is built only from the records the build promoted for the chapters in
    ``executed`` (paths of the executed chapters that are pages of this book; their
    records are ``build/executed/<nb>.claims.json``), which also give the chapter
    titles, the links of each row to its row in the chapter's claims table, each chapter's
    provenance and the sentence on the build's settings. ``notebooks`` limits the
    chapters (default: all); ``cached`` maps a chapter to whether this build took it
    from its cache.
    """
    from .. import paper as claims  # 2.8 s (python -X importtime), which --help needs not

    ledger = claims.load_ledger(paths.ledger)
    executed = [Path(p) for p in (executed or [])]
    if notebooks is not None:
        executed = [p for p in executed if p.stem in set(notebooks)]
    records, provs, anchors, notes, lines = [], {}, {}, {}, {}
    for p in executed:
        recs = chapter_records(paths, p.stem)
        records += recs
        provs[p.stem] = cached_manifest(p.stem, paths).get("provenance", {})
        for cid in claim_anchors(p):
            anchors.setdefault(cid, f"{p.stem}.html#{claims.anchor_id(cid)}")
        notes[p.stem] = provenance_markdown(
            provs[p.stem], cached=(cached or {}).get(p.stem), table=False)
        lines[p.stem] = summary_line(provs[p.stem], cached=(cached or {}).get(p.stem))
    table = claims.report(ledger, records)
    titles = {p.stem: notebook_title(p) for p in executed}
    body = build_mode_note(provs) + "\n\n" + claims.render_markdown(
        table, chapters=titles, linked=set(titles), anchors=anchors, notes=notes,
        provenance=lines)
    template = paths.book / f"{REPORT_PAGE}.md"
    text = template.read_text(encoding="utf-8") if template.exists() else \
        f"# Reproduction report\n\n{REPORT_MARKER}\n"
    if REPORT_MARKER not in text:
        text += "\n" + REPORT_MARKER + "\n"
    dest.write_text(text.replace(REPORT_MARKER, body), encoding="utf-8")
    return table


def settings_substitutions(provenances: dict) -> dict:
    """The intro's words on the settings of this build, as the MyST substitution
    ``build_settings`` (the intro reads "In words, {{ build_settings }}, with ..."): "at the paper's
    settings" only when every chapter ran with every parameter at its default (as
    :func:`build_mode_note` decides), else the quick build or the changed settings named."""
    note = build_mode_note(provenances)
    if note.startswith("This build ran every chapter at the paper's settings"):
        text = "at the paper's settings"
    elif note.startswith("**This build is a quick one**"):
        text = ("in this quick build (`fast = True` in every chapter: shorter horizons and "
                "fewer seeds than the paper's settings, so some figures differ from a build "
                "at the paper's settings)")
    else:
        text = ("at this build's settings, which are not all the paper's (the "
                "[reproduction report](reproduction.md) names what changed)")
    return {"build_settings": text}


def write_substitutions(config: Path, values: dict):
    """Add ``values`` to the MyST substitutions (``parse.myst_substitutions``) of a staged
    ``_config.yml``: the pages read them as ``{{ name }}`` (the intro's counts of claims,
    from the same records as the report)."""
    conf = yaml.safe_load(config.read_text(encoding="utf-8")) or {}
    parse = conf.setdefault("parse", {})
    parse["myst_substitutions"] = {**(parse.get("myst_substitutions") or {}), **values}
    config.write_text(yaml.safe_dump(conf, sort_keys=False, allow_unicode=True), encoding="utf-8")
