"""MkDocs hooks of the whipple-rl site (``hooks:`` in mkdocs.yml).

1. ``on_config``: nav entries whose Markdown file does not exist (yet) are dropped, with an INFO
   line, so that the guides written by other packages join the site as soon as they exist.
2. ``on_page_markdown``: a line ``<!-- tutorial: NAME.py -->`` in a page is replaced by the
   tutorial script ``docs/tutorials/NAME.py`` (jupytext py:percent) rendered as Markdown: its
   Markdown cells as text, its code cells as Python code blocks. The script stays the single
   source: it is what ``tests/test_tutorials.py`` runs.
3. Tables generated from the code, so that the pages cannot drift from it: ``<!-- table: settings -->``
   (``whipple_rl.settings.SETTINGS``), ``<!-- table: observation -->`` (``feature_names``) and
   ``<!-- table: curriculum -->`` (``ResetRanges.for_part``, Table 5).
"""
from __future__ import annotations

import logging
import re
from pathlib import Path

log = logging.getLogger("mkdocs.hooks.whipple_rl")

_DIRECTIVE = re.compile(r"^<!--\s*tutorial:\s*(?P<name>[\w.\-]+\.py)\s*-->\s*$", re.MULTILINE)
_CELL = re.compile(r"^# %%(?P<rest>.*)$")


def _prune(nav, docs_dir: Path):
    out = []
    for item in nav:
        if isinstance(item, str):
            if item.endswith(".md") and not (docs_dir / item).exists():
                log.info("nav: %s does not exist yet, left out", item)
                continue
            out.append(item)
        elif isinstance(item, dict):
            new = {}
            for title, value in item.items():
                if isinstance(value, list):
                    value = _prune(value, docs_dir)
                    if not value:
                        continue
                elif isinstance(value, str) and value.endswith(".md") and "://" not in value \
                        and not (docs_dir / value).exists():
                    log.info("nav: %s (%s) does not exist yet, left out", value, title)
                    continue
                new[title] = value
            if new:
                out.append(new)
        else:
            out.append(item)
    return out


def on_config(config):
    if config.get("nav"):
        config["nav"] = _prune(config["nav"], Path(config["docs_dir"]))
    return config


_FIGURE = re.compile(r"""OUT / ["']([\w\-/]+\.png)["']|tutorial-output/\d\d/([\w\-/]+\.png)""")


def _figures(code: str, images_dir: Path | None, rel: str) -> list[str]:
    """Markdown images of the figures a code cell writes, where a copy exists in ``images_dir``."""
    if images_dir is None:
        return []
    out = []
    for m in _FIGURE.finditer(code):
        name = m.group(1) or m.group(2)
        if (images_dir / name).exists() and name not in out:
            out.append(name)
    return [f"![{Path(n).stem.replace('_', ' ')}]({rel}{n})" for n in out]


def percent_to_markdown(text: str, images_dir: Path | None = None, rel: str = "") -> str:
    """A jupytext py:percent script as Markdown (Markdown cells as text, code cells as code blocks).

    ``images_dir``: where copies of the script's figures lie (``docs/tutorials/img/<script>/``,
    written by ``_page_figures.py``); a figure the code cell writes (``OUT / "name.png"``) is shown
    after the cell, linked as ``rel + name``.
    """
    lines = text.splitlines()
    # drop a leading jupytext YAML header "# ---" ... "# ---"
    if lines and lines[0].strip() == "# ---":
        for i in range(1, len(lines)):
            if lines[i].strip() == "# ---":
                lines = lines[i + 1:]
                break
    cells: list[tuple[str, list[str]]] = []
    kind, body = None, []
    for line in lines:
        m = _CELL.match(line)
        if m:
            if kind is not None:
                cells.append((kind, body))
            kind = "markdown" if "[markdown]" in m.group("rest") else "code"
            body = []
        elif kind is not None:
            body.append(line)
    if kind is not None:
        cells.append((kind, body))
    parts = []
    for kind, body in cells:
        while body and not body[0].strip():
            body = body[1:]
        while body and not body[-1].strip():
            body = body[:-1]
        if not body:
            continue
        if kind == "markdown":
            parts.append("\n".join(re.sub(r"^# ?", "", ln) if ln.startswith("#") else ln for ln in body))
        else:
            code = "\n".join(body)
            parts.append("```python\n" + code + "\n```")
            parts.extend(_figures(code, images_dir, rel))
    return "\n\n".join(parts) + "\n"


_GUIDES = re.compile(r"^(?P<indent>[ ]*)<!--\s*guides\s*-->\s*$", re.MULTILINE)
_TABLE = re.compile(r"^<!--\s*table:\s*(?P<name>[\w-]+)\s*-->\s*$", re.MULTILINE)


def _fmt_interval(iv, digits=3):
    a, b = (round(float(v), digits) for v in iv)
    a, b = (int(v) if float(v).is_integer() else v for v in (a, b))
    return f"{a}" if a == b else f"{a} .. {b}"


def settings_table() -> str:
    from whipple_rl.settings import PREVIEW_TIME, SETTINGS

    rows = ["| settings | yaw in the state | preview distance ds | distance t0 | rho_y | chi1 | chi2 | algorithm | n_obs |",
            "|---|---|---|---|---|---|---|---|---|"]
    for s in SETTINGS.values():
        spacing = f"v * {PREVIEW_TIME} s" if s.preview_spacing == "velocity" else f"{s.preview_spacing:g} m"
        t0 = "d(P, P_P0)" if s.distance == "rear" else "d(Q, P_Q0)"
        yaw = "q' (cos, sin)" if s.yaw_unit_vector else "q (angle)"
        if s.observation == "relative":
            yaw = "none (path-relative)"
        rows.append(f"| `{s.name}` | {yaw} | {spacing} | {t0} | "
                    f"{s.reward_shape} | {s.chi1:g} | {s.chi2:g} | {s.algorithm} | {s.n_obs} |")
    return "\n".join(rows)


def observation_table() -> str:
    from whipple_rl.settings import feature_names

    q_prime, q = feature_names("prop"), feature_names("alt1")
    units = {"x_P": "m", "y_P": "m", "yaw": "rad", "yaw_x": "1", "yaw_y": "1", "roll": "rad", "steer": "rad",
             "theta_R": "rad", "theta_F": "rad", "roll_rate": "rad/s", "steer_rate": "rad/s",
             "theta_F_rate": "rad/s"}
    def cell(names, i):
        if i >= len(names):
            return ""
        n = names[i]
        return f"`{n}` ({units.get(n, 'm' if n.startswith('t_P') else '')})"

    rows = ["| index | with q' (16 values: prop, alt2 .. alt5) | with q (15 values: alt1) |", "|---|---|---|"]
    for i in range(max(len(q_prime), len(q))):
        rows.append(f"| {i} | {cell(q_prime, i)} | {cell(q, i)} |")
    return "\n".join(rows)


def curriculum_table() -> str:
    from whipple_rl.envs.ranges import ResetRanges

    parts = [ResetRanges.for_part(k) for k in (1, 2, 3, 4)]
    rows = ["| parameter | part 1 | part 2 | part 3 | part 4 |", "|---|---|---|---|---|"]
    rows.append("| forward speed v (m/s) | " + " | ".join(_fmt_interval(r.speed) for r in parts) + " |")
    rows.append("| arc radius abs(R) (m) | " + " | ".join(_fmt_interval(r.path.arc_radius) for r in parts) + " |")
    rows.append("| lane-change length L_P (m) | " + " | ".join(_fmt_interval(r.path.lane_length) for r in parts)
                + " |")
    rows.append("| lane-change width abs(W_P) (m) | " + " | ".join(_fmt_interval(r.path.lane_width) for r in parts)
                + " |")
    return "\n".join(rows)


#: the guides of the site, in reading order (file, title, one line); only existing files are listed
GUIDES = [
    ("bicycle.md", "The bicycle", "the Exudyn Whipple model, minimal coordinates, the steering drive, linear analysis"),
    ("paths.md", "Paths", "lines, arcs and lane changes; random and benchmark paths; nearest point and preview"),
    ("environment.md", "The environment", "the TorchRL env: keys, resets, termination, episodes, Gymnasium"),
    ("custom-transforms.md", "Custom transforms", "your own observation or reward on top of the env"),
    ("training.md", "Training", "SAC presets, the curriculum, checkpoints, sweeps"),
    ("evaluation.md", "Evaluation", "rides, speed sweeps, figures, exported policies, SHAP"),
    ("baseline.md", "Baseline controller", "the gain-scheduled LQR path follower"),
]


def guides_list(docs_dir: Path, prefix: str = "") -> str:
    return "\n".join(f"- [{title}]({prefix}{name}): {line}" for name, title, line in GUIDES
                      if (docs_dir / name).exists())


TABLES = {"settings": settings_table, "observation": observation_table, "curriculum": curriculum_table}


def on_page_markdown(markdown, page, config, files):
    def table(m):
        name = m.group("name")
        if name not in TABLES:
            raise ValueError(f"{page.file.src_path}: unknown table {name!r}; known: {', '.join(TABLES)}")
        return TABLES[name]()

    markdown = _TABLE.sub(table, markdown)
    def guides(m):
        depth = page.file.src_uri.count("/")
        lines = guides_list(Path(config["docs_dir"]), "../" * depth).splitlines()
        return "\n".join(m.group("indent") + ln for ln in lines)

    markdown = _GUIDES.sub(guides, markdown)

    def expand(m):
        src = Path(page.file.abs_src_path).parent / m.group("name")
        if not src.exists():
            raise FileNotFoundError(f"{page.file.src_path}: tutorial script {src} not found")
        images = src.parent / "img" / src.stem
        rel = f"docs/tutorials/{src.name}"
        tip = (f'!!! tip "Run it"\n    `python {rel}` runs the full form, `WHIPPLE_RL_TUTORIAL_SHORT=1 python {rel}` '
               f"the short form that the tests run (`tests/test_tutorials.py`); outputs go to `tutorial-output/` "
               f"in the current folder. As a notebook: `jupytext --to notebook {rel}`.\n\n")
        return tip + percent_to_markdown(src.read_text(encoding="utf-8"), images, f"img/{src.stem}/")

    return _DIRECTIVE.sub(expand, markdown)
