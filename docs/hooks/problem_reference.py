"""MkDocs hook: the problem-file reference, generated from the pydantic schema at build time.

Replaces the line ``<!-- problem-schema -->`` of a page with one table per section of a
problem file, read from :class:`pedi_opt.problem.KickProblem` (field names, types, units
from the descriptions, defaults, bounds, descriptions).  Nothing is copied by hand, so a
field added to the schema appears in the reference at the next build.
"""

from __future__ import annotations

import re
import typing

import annotated_types as at
from pydantic import BaseModel
from pydantic_core import PydanticUndefined

MARKER = "<!-- problem-schema -->"
_UNIT = re.compile(r"\s*\[([^\[\]]+)\]")


def _models(tp) -> list[type[BaseModel]]:
    """Pydantic models inside an annotation (Optional[Model], list[Model], Model)."""
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return [tp]
    return [m for a in typing.get_args(tp) for m in _models(a)]


def _type_name(tp) -> str:
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is typing.Annotated:
        return _type_name(args[0])
    if origin is typing.Literal:
        return " \\| ".join(f"`{a!r}`".replace("'", '"') for a in args)
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        names = [_type_name(a) for a in args if a is not type(None)]
        return " \\| ".join(names) + (" or null" if type(None) in args else "")
    if origin in (list, tuple):
        return f"list of {_type_name(args[0])}" if args else "list"
    if origin is dict:
        return "mapping"
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return f"section `{tp.__name__}`"
    return getattr(tp, "__name__", str(tp))


def _optional_args(tp) -> list:
    """``tp`` itself, or the non-None members of an ``Optional``/``Union`` annotation."""
    if typing.get_origin(tp) in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        return [a for a in typing.get_args(tp) if a is not type(None)]
    return [tp]


def _item_bounds(tp) -> list[str]:
    """Bounds on the entries of a list field (``list[Annotated[float, Field(ge=..)]]``), through
    ``Annotated`` and ``Optional`` wrappers."""
    origin = typing.get_origin(tp)
    if origin is typing.Annotated:
        return _item_bounds(typing.get_args(tp)[0])
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        return [b for a in typing.get_args(tp) if a is not type(None) for b in _item_bounds(a)]
    if origin is list and typing.get_args(tp):
        item = typing.get_args(tp)[0]
        if typing.get_origin(item) is typing.Annotated:
            out = []
            for a in typing.get_args(item)[1:]:
                for m in list(getattr(a, "metadata", [])) if hasattr(a, "metadata") else [a]:
                    for cls, sym, attr in ((at.Gt, ">", "gt"), (at.Ge, ">=", "ge"), (at.Lt, "<", "lt"),
                                           (at.Le, "<=", "le")):
                        if isinstance(m, cls):
                            out.append(f"{sym} {getattr(m, attr):.6g}")
            return out
    return []


def _bounds(info, tp) -> str:
    parts = []
    metas = list(info.metadata)
    for t in _optional_args(tp):  # Optional[Annotated[...]] keeps its bounds inside the Union
        if typing.get_origin(t) is typing.Annotated:
            for a in typing.get_args(t)[1:]:
                metas += list(getattr(a, "metadata", [])) if hasattr(a, "metadata") else [a]
    for m in metas:
        for cls, sym, attr in ((at.Gt, ">", "gt"), (at.Ge, ">=", "ge"), (at.Lt, "<", "lt"), (at.Le, "<=", "le")):
            if isinstance(m, cls):
                parts.append(f"{sym} {getattr(m, attr):.6g}")
        if isinstance(m, at.MinLen) and isinstance(getattr(m, "min_length", None), int):
            parts.append(f"length >= {m.min_length}")
        if isinstance(m, at.MaxLen) and isinstance(getattr(m, "max_length", None), int):
            parts.append(f"length <= {m.max_length}")
    parts += [f"each {p}" for p in _item_bounds(tp)]
    out = []
    for p in parts:  # keep order, drop duplicates
        if p not in out:
            out.append(p)
    lengths = [p for p in out if p.startswith("length")]
    if len(lengths) == 2 and lengths[0].split()[-1] == lengths[1].split()[-1]:
        out = [p for p in out if not p.startswith("length")] + [f"exactly {lengths[0].split()[-1]} values"]
    return ", ".join(out)


def _default(info) -> str:
    if info.is_required():
        return "**required**"
    value = info.default
    if value is PydanticUndefined and info.default_factory is not None:
        value = info.default_factory()
    if isinstance(value, BaseModel):
        text = ", ".join(f"{k}: {v}" for k, v in value.model_dump().items() if not isinstance(v, dict))
        return f"`{{{text}}}`" if text and len(text) < 60 and len(type(value).model_fields) <= 4 else "see its table"
    if value is None:
        return "null"
    return f"`{value!r}`".replace("'", '"')


def field_rows(model: type[BaseModel], prefix: str = "") -> list[tuple[str, list[tuple[str, ...]]]]:
    """Tables of a model and its nested sections: ``[(section path, [(field, type, unit, default, bounds, doc)])]``."""
    rows, nested = [], []
    for name, info in model.model_fields.items():
        path = f"{prefix}{name}"
        desc = (info.description or "").strip()
        m = _UNIT.search(desc)
        unit = m.group(1) if m else (_UNIT.search(model.__doc__ or "").group(1)
                                     if _UNIT.search(model.__doc__ or "") else "")
        doc = _UNIT.sub("", desc, count=1).strip().rstrip(",") or "-"
        rows.append((f"`{path}`", _type_name(info.annotation), unit, _default(info),
                     _bounds(info, info.annotation), doc))
        for sub in _models(info.annotation):
            nested += field_rows(sub, f"{path}.")
    title = prefix.rstrip(".") or "(top level)"
    doc = (model.__doc__ or "").strip().splitlines()[0] if model.__doc__ else ""
    return [(f"{title}|{doc}", rows)] + nested


def problem_reference_markdown() -> str:
    """The reference tables as Markdown."""
    from pedi_opt.problem import KickProblem

    out = []
    for head, rows in field_rows(KickProblem):
        title, doc = head.split("|", 1)
        out.append(f"### `{title}`\n\n{doc}\n" if title != "(top level)" else f"### Top level\n\n{doc}\n")
        out.append("| field | type | unit | default | bounds | meaning |")
        out.append("|---|---|---|---|---|---|")
        for r in rows:
            out.append("| " + " | ".join(c.replace("|", "\\|") if i != 1 else c for i, c in enumerate(r)) + " |")
        out.append("")
    return "\n".join(out)


def on_page_markdown(markdown, page, config, files):  # noqa: D103 (MkDocs hook)
    if MARKER in markdown:
        return markdown.replace(MARKER, problem_reference_markdown())
    return markdown
