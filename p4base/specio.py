"""Shared spec machinery: unit-suffixed YAML keys, one-line validation errors, and a YAML
loader that rejects duplicate keys. Used by the design spec (``motor_design.spec``) and the
vehicle spec (``vehicle.spec``), so both report bad input the same way.
"""

from __future__ import annotations

import difflib
from typing import Annotated

import yaml
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    PlainSerializer,
    ValidationError,
    model_validator,
)

__all__ = [
    "SpecError",
    "SpecModel",
    "UniqueKeyLoader",
    "format_validation_error",
    "load_yaml_mapping",
    "read_limited",
    "si_unit",
]


class SpecError(ValueError):
    """Bad input: the message is one line naming the field, the value and what is allowed."""


def si_unit(scale: float, *metadata):
    """A float whose spec value is multiplied by ``scale`` to give SI (and divided back
    when the spec is written out); ``metadata`` (constraints) apply to the spec value."""
    return Annotated[
        (
            float,
            *metadata,
            AfterValidator(lambda v: v * scale),
            PlainSerializer(lambda v: v / scale, return_type=float),
        )
    ]


class SpecModel(BaseModel):
    """Strict: unknown keys are errors; frozen; defaults validated; no NaN or infinity in a
    number (a spec states finite quantities)."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True, allow_inf_nan=False)

    @model_validator(mode="before")
    @classmethod
    def _no_bool_for_numbers(cls, data):
        """true/false is not a count or a quantity (pydantic would read true as 1)."""
        if isinstance(data, dict):
            for name, f in cls.model_fields.items():
                key = f.alias or name
                value = data.get(key)
                kind = _numeric(f.annotation)
                if kind == "number" and isinstance(value, bool):
                    raise ValueError(f"{key} = {value}: must be a number, not true/false")
                if kind == "numbers" and isinstance(value, (list, tuple)) and any(isinstance(v, bool) for v in value):
                    raise ValueError(f"{key} = {list(value)}: must be numbers, not true/false")
        return data


def _numeric(annotation) -> str | None:
    """"number" for a float or int field (optional or not), "numbers" for a list or tuple of
    them, else None; ``Annotated`` constraints and unit types looked through."""
    import typing

    def base(a):
        while typing.get_origin(a) is typing.Annotated:
            a = typing.get_args(a)[0]
        return a

    a = base(annotation)
    args = [base(x) for x in typing.get_args(a)]
    if type(None) in args:  # optional: what it is when given
        rest = [x for x in args if x is not type(None)]
        return _numeric(rest[0]) if len(rest) == 1 else None
    if a in (int, float):
        return "number"
    if typing.get_origin(a) in (list, tuple) and args and all(x in (int, float, Ellipsis) for x in args):
        return "numbers"
    return None


def _model_at(model: type[BaseModel], loc: tuple) -> type[BaseModel] | None:
    """The pydantic model class found by following ``loc`` (aliases) from ``model``."""
    for key in loc:
        if not (isinstance(model, type) and issubclass(model, BaseModel)):
            return None
        field = next(
            (f for n, f in model.model_fields.items() if (f.alias or n) == key), None
        )
        if field is None:
            return None
        ann = field.annotation
        candidates = [ann, *getattr(ann, "__args__", ())]
        model = next(
            (c for c in candidates if isinstance(c, type) and issubclass(c, BaseModel)),
            None,
        )
    return model


def _keys(model: type[BaseModel]) -> list[str]:
    return [f.alias or n for n, f in model.model_fields.items()]


def format_validation_error(exc: ValidationError, root: type[BaseModel]) -> str:
    """One line for the first error: the field, the value, what is allowed."""
    # an unknown key is usually a misspelt one, which also makes a key missing: say it first
    errors = sorted(
        exc.errors(include_url=False), key=lambda e: e["type"] != "extra_forbidden"
    )
    e = errors[0]
    loc = tuple(
        x
        for x in e["loc"]
        if not (isinstance(x, str) and x in ("str", "MagnetSpec", "IronSpec"))
    )
    where = ".".join(str(x) for x in loc) or "spec"
    kind = e["type"]
    if kind == "extra_forbidden":
        parent = _model_at(root, loc[:-1]) or root
        keys = _keys(parent)
        close = difflib.get_close_matches(str(loc[-1]), keys, n=1)
        hint = f" (did you mean {close[0]}?)" if close else ""
        msg = f"{where}: unknown key{hint}; expected one of: {', '.join(keys)}"
    elif kind == "missing":
        msg = f"{where}: missing required key"
    else:
        text = e["msg"].removeprefix("Value error, ")
        if (
            kind.startswith(
                (
                    "greater",
                    "less",
                    "too_",
                    "literal",
                    "int_",
                    "float_",
                    "bool_",
                    "string_",
                    "list_",
                    "dict_",
                )
            )
            or "input" in e
            and not isinstance(e["input"], dict)
        ):
            value = repr(e.get("input"))
            value = value if len(value) <= 80 else value[:77] + "..."  # one readable line, whatever the input
            msg = f"{where} = {value}: {text}"
        else:
            msg = f"{where}: {text}"
    if len(errors) > 1:
        msg += f" (and {len(errors) - 1} more error{'s' if len(errors) > 2 else ''})"
    return msg


MAX_SPEC_BYTES = 1_000_000  # a spec is a few kB; a cycle or a map is a file of its own
MAX_ALIASES = 100  # YAML anchors used (a "billion laughs" document needs thousands)
MAX_DEPTH = 50  # nesting of mappings and sequences
MAX_NODES = 100_000  # values after the aliases are expanded


class _Limit(yaml.YAMLError):
    """A document beyond the loader's limits."""


class UniqueKeyLoader(yaml.SafeLoader):
    """A YAML loader that rejects duplicate keys (PyYAML silently keeps the last one) and
    documents beyond its limits: more than ``MAX_ALIASES`` aliases, nesting deeper than
    ``MAX_DEPTH``."""

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            self._aliases = getattr(self, "_aliases", 0) + 1
            if self._aliases > MAX_ALIASES:
                raise _Limit(f"more than {MAX_ALIASES} aliases (anchors used with *)")
        self._depth = getattr(self, "_depth", 0) + 1
        try:
            if self._depth > MAX_DEPTH:
                raise _Limit(f"nested deeper than {MAX_DEPTH} levels")
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


def _expanded_size(data, cap: int) -> int:
    """How many values ``data`` holds with every alias expanded, counted up to ``cap``."""
    count, stack = 0, [data]
    while stack and count <= cap:
        x = stack.pop()
        count += 1
        if isinstance(x, dict):
            stack.extend(x.keys())
            stack.extend(x.values())
        elif isinstance(x, list):
            stack.extend(x)
    return count


def _construct_mapping(loader, node, deep=False):
    seen = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise SpecError(
                f"{key}: duplicate key at line {key_node.start_mark.line + 1}"
            )
        seen[key] = True
    return yaml.SafeLoader.construct_mapping(loader, node, deep)


UniqueKeyLoader.add_constructor(
    yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping
)


def read_limited(path, most: int, what: str) -> bytes:
    """The bytes of a regular file of at most ``most`` bytes; one-line :class:`SpecError`
    otherwise. A device, a pipe or a folder is refused before it is opened (``/dev/zero``
    never ends, a FIFO blocks), and the read stops after ``most`` + 1 bytes whatever the
    file's size said."""
    import stat
    from pathlib import Path

    path = Path(path)
    try:
        st = path.stat()
        if not stat.S_ISREG(st.st_mode):
            kind = "a folder" if stat.S_ISDIR(st.st_mode) else "not a regular file"
            raise SpecError(f"{path}: {what} is {kind}")
        if st.st_size > most:
            raise SpecError(f"{path}: {st.st_size} bytes; {what} has at most {most}")
        with open(path, "rb") as f:
            raw = f.read(most + 1)
    except OSError as e:
        raise SpecError(f"{path}: cannot read {what} ({e.strerror or e})") from None
    if len(raw) > most:
        raise SpecError(f"{path}: more than {most} bytes; {what} has at most {most}")
    return raw


def read_spec_text(path, what: str = "the spec") -> str:
    """A spec file's text: UTF-8 (a byte-order mark allowed), at most ``MAX_SPEC_BYTES``;
    one-line :class:`SpecError` for a file that cannot be read, is too large or is not text."""
    raw = read_limited(path, MAX_SPEC_BYTES, what)
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise SpecError(f"{path}: {what} is not UTF-8 text (byte {e.start}); save it as UTF-8") from None


def load_yaml_mapping(text: str, where: str) -> dict:
    """Parse YAML text that must be a mapping; :class:`SpecError` with the line otherwise.
    Safe loader only, with limits: size, aliases, nesting, expanded size."""
    if len(text) > MAX_SPEC_BYTES:
        raise SpecError(f"{where}: {len(text)} characters; a spec has at most {MAX_SPEC_BYTES}")
    try:
        data = yaml.load(text, Loader=UniqueKeyLoader)
    except _Limit as e:
        raise SpecError(f"{where}: refused: {e}") from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        line = f" at line {mark.line + 1}" if mark else ""
        raise SpecError(
            f"{where}: not valid YAML{line}: {' '.join(str(getattr(e, 'problem', e)).split())[:160]}"
        ) from None
    except TypeError:  # a key that is a list or a mapping (? [a, b]: ...)
        raise SpecError(f"{where}: a key must be a plain name, not a list or a mapping") from None
    except ValueError as e:  # e.g. an integer of thousands of digits
        raise SpecError(f"{where}: {' '.join(str(e).split())[:160]}") from None
    except RecursionError:
        raise SpecError(f"{where}: refused: nested too deeply") from None
    if _expanded_size(data, MAX_NODES) > MAX_NODES:
        raise SpecError(f"{where}: refused: more than {MAX_NODES} values once its aliases are expanded")
    if not isinstance(data, dict):
        raise SpecError(
            f"{where}: the spec must be a mapping of sections, got {type(data).__name__}"
        )
    return data
