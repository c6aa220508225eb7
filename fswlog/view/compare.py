"""``--compare KEY=V1,V2,...``: further replays of a weld, one per parameter value."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from .. import params as params_mod
from ..errors import ParameterError
from .paths import sanitise


@dataclass(frozen=True, slots=True)
class Variant:
    """One ``--compare`` replay: a parameter set and the suffix of its entities.

    Attributes
    ----------
    key
        The parameter, ``section.key`` (``twin.K_i``).
    value
        Its value as given (``800``).
    suffix
        Appended to the entity labels (``K_i_800``).
    """

    key: str
    value: str
    suffix: str

    @property
    def assignment(self) -> str:
        """The override ``section.key=value`` of this replay."""
        return f"{self.key}={self.value}"


#: What :func:`variants` accepts: one ``--compare`` text, several, or parsed variants.
CompareSpec = str | Sequence[str] | Sequence[Variant] | None


def _value_suffix(text: str) -> str:
    return sanitise(text.replace("-", "m").replace(".", "p").replace("+", ""))


def parse_compare(spec: str | Sequence[str] | None) -> tuple[Variant, ...]:
    """Parse ``--compare KEY=V1,V2,...`` (one text or several) into replay variants.

    Each text sweeps one parameter; several texts give the union of their variants (not
    the product). The entity suffix is ``<key>_<value>`` with ``.`` → ``p`` and
    ``-`` → ``m`` in the value: ``twin.K_i=800,1200`` → ``K_i_800``, ``K_i_1200``.

    Raises
    ------
    ParameterError
        A malformed text, an unknown parameter, an invalid value or a duplicate variant.
    """
    if spec is None:
        return ()
    texts = [spec] if isinstance(spec, str) else list(spec)
    out: list[Variant] = []
    seen: set[str] = set()
    for text in texts:
        if "=" not in text:
            raise ParameterError(f"--compare {text!r}: expected section.key=V1,V2,... "
                                 "(e.g. twin.K_i=800,1200)")
        key, rhs = (s.strip() for s in text.split("=", 1))
        values = [v.strip() for v in rhs.split(",")]
        if "." not in key or not all(values):
            raise ParameterError(f"--compare {text!r}: expected section.key=V1,V2,... "
                                 "(e.g. twin.K_i=800,1200)")
        for v in values:
            try:
                params_mod.with_overrides(params_mod.Experiment(), [f"{key}={v}"])
            except ParameterError as err:
                msg = err.message
                prefix = f"--set {key + '=' + v!r}: "
                msg = msg[len(prefix):] if msg.startswith(prefix) else msg
                raise ParameterError(f"--compare {text!r}: {msg}") from err
            suffix = f"{sanitise(key.split('.', 1)[1])}_{_value_suffix(v)}"
            if suffix in seen:
                raise ParameterError(f"--compare {text!r}: {key}={v} is given twice")
            seen.add(suffix)
            out.append(Variant(key=key, value=v, suffix=suffix))
    return tuple(out)


def variants(compare: CompareSpec) -> tuple[Variant, ...]:
    """*compare* as variants: texts are parsed (:func:`parse_compare`), variants kept.

    Raises
    ------
    ParameterError
        As :func:`parse_compare`.
    """
    if compare is None:
        return ()
    if isinstance(compare, str):
        return parse_compare(compare)
    items = list(compare)
    parsed = [v for v in items if isinstance(v, Variant)]
    if items and len(parsed) == len(items):
        return tuple(parsed)
    return parse_compare([str(v) for v in items])
