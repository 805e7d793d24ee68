"""Save and load fitted labelers: skops files, which load without running code, or joblib pickles, which are code.

A pickle (what :mod:`joblib` and :mod:`pickle` write) is a program: loading one
runs whatever it holds, so a ``.joblib`` model must come from someone you
trust. A ``.skops`` file (:mod:`skops.io`) holds data only; loading it builds
the objects it names, and :func:`load_model` lets it name the types of
numpy, scipy and scikit-learn that skops trusts and the classes of this
package, nothing else.
"""

from __future__ import annotations

import copy
import functools
import importlib
import inspect
import os
import zipfile
from pathlib import Path

from ._capture import _atomic_target, _spell

__all__ = ["load_model", "save_model"]

_PICKLE_SUFFIXES = (".joblib", ".pkl", ".pickle")
_FORMATS = ("skops", "joblib")


def _format_of(path: Path) -> str:
    """``'joblib'`` for a pickle's extension, ``'skops'`` for any other."""
    return "joblib" if path.suffix.lower() in _PICKLE_SUFFIXES else "skops"


def _own_classes(type_names) -> list:
    """The names among ``type_names`` that are classes of this package (what a skops file may name beyond skops' own)."""
    own = []
    for name in type_names:
        module, _, attribute = name.rpartition(".")
        if module != "sklearn_mocap" and not module.startswith("sklearn_mocap."):
            continue
        try:
            obj = getattr(importlib.import_module(module), attribute)
        except (ImportError, AttributeError):
            continue
        # A class defined where the name says, not a function or a name imported from elsewhere.
        if inspect.isclass(obj) and obj.__module__ == module:
            own.append(name)
    return own


class _Table:
    """A pandas DataFrame or Series as plain lists, for skops (which cannot store pandas objects).

    Fitted estimators keep some reports as DataFrames (``search_history_``,
    ``features_``); :func:`save_model` stores them as this record and
    :func:`load_model` builds them back.
    """

    def __init__(self, table):
        import pandas as pd

        self.series = isinstance(table, pd.Series)
        frame = table.to_frame() if self.series else table
        self.columns = [str(c) for c in frame.columns]
        self.values = [frame[c].tolist() for c in frame.columns]
        self.dtypes = [str(t) for t in frame.dtypes]
        self.index = frame.index.tolist()
        self.index_name = frame.index.name
        self.attrs = dict(table.attrs)

    def table(self):
        import pandas as pd

        frame = pd.DataFrame(dict(zip(self.columns, self.values)), index=pd.Index(self.index, name=self.index_name))
        frame = frame.astype(dict(zip(self.columns, self.dtypes)))
        out = frame[self.columns[0]] if self.series else frame
        out.attrs.update(self.attrs)
        return out


def _swap_tables(obj, memo, to_records):
    """``obj`` with every DataFrame/Series inside replaced by a :class:`_Table` (or back, ``to_records=False``).

    Saving (``to_records``) copies what it changes, so the caller's estimator
    is untouched; loading changes the freshly loaded objects in place. Objects
    referenced twice stay one object.
    """
    import pandas as pd

    key = id(obj)
    if key in memo:
        return memo[key]
    if to_records and isinstance(obj, (pd.DataFrame, pd.Series)):
        out = memo[key] = _Table(obj)
    elif not to_records and isinstance(obj, _Table):
        out = memo[key] = obj.table()
    elif isinstance(obj, (list, tuple)):
        items = [_swap_tables(v, memo, to_records) for v in obj]
        changed = any(a is not b for a, b in zip(items, obj))
        out = memo[key] = (type(obj)(items) if isinstance(obj, list) or type(obj) is tuple else obj) if changed else obj
    elif isinstance(obj, dict):
        items = {k: _swap_tables(v, memo, to_records) for k, v in obj.items()}
        changed = any(items[k] is not obj[k] for k in obj)
        out = memo[key] = (items if to_records else (obj.update(items) or obj)) if changed else obj
    elif hasattr(obj, "__dict__") and type(obj).__module__.split(".")[0] in ("sklearn_mocap", "sklearn"):
        memo[key] = obj  # a cycle comes back to the object itself
        attrs = {k: _swap_tables(v, memo, to_records) for k, v in vars(obj).items()}
        changed = {k: v for k, v in attrs.items() if v is not vars(obj)[k]}
        out = obj
        if changed:
            out = copy.copy(obj) if to_records else obj
            vars(out).update(changed)
        memo[key] = out
    else:
        out = obj
    return out


def _check_model_file(path, fmt, target) -> None:
    """Raise :class:`OSError` unless the model file at ``path`` reads back (a write cut short does not)."""
    import joblib

    try:
        if fmt == "skops":
            import skops.io

            skops.io.get_untrusted_types(file=path)  # reads the zip's directory, at its end
        else:
            joblib.load(path)
    except Exception as exc:  # a file cut short fails in many ways
        raise OSError(
            f"Cannot write {target}: the file written does not read back ({exc.__class__.__name__}: {exc}); "
            "is the disk full? Nothing was changed."
        ) from None


def save_model(estimator, path, *, format=None):
    """Save a fitted estimator to ``path``, atomically, checked by reading it back.

    Parameters
    ----------
    estimator : object
        Typically a fitted :class:`~sklearn_mocap.MarkerLabeler`. The versions
        of sklearn-mocap, scikit-learn and numpy are saved with it, and
        :func:`load_model` warns when they differ.
    path : str or path-like
        Target file; overwritten if it exists, only once the new file is complete.
    format : {'skops', 'joblib'}, optional
        ``'skops'`` (:mod:`skops.io`: loads without running code) or
        ``'joblib'`` (a pickle: loading it runs code). Default: ``'joblib'``
        for a name ending in ``.joblib``, ``.pkl`` or ``.pickle``, else ``'skops'``.

    Examples
    --------
    >>> import os, tempfile
    >>> from sklearn_mocap.io import load_model, save_model
    >>> from sklearn_mocap.markers import get_marker_model
    >>> path = os.path.join(tempfile.mkdtemp(), "model.skops")
    >>> save_model(get_marker_model(["LASI", "RASI"]), path)
    >>> load_model(path).names
    ('LASI', 'RASI')
    """
    import joblib

    path = Path(os.fspath(path))
    fmt = _format_of(path) if format is None else format
    if fmt not in _FORMATS:
        raise ValueError(f"format must be 'skops' or 'joblib'; got {format!r}.")
    check = functools.partial(_check_model_file, fmt=fmt, target=path)
    with _atomic_target(path, suffix=path.suffix, verify=check) as tmp:
        if fmt == "skops":
            import skops.io

            skops.io.dump(_swap_tables(estimator, {}, to_records=True), tmp, compression=zipfile.ZIP_DEFLATED)
        else:
            joblib.dump(estimator, tmp)


def load_model(path, *, allow_pickle=False):
    """Load a model saved by :func:`save_model` (or ``sklearn-mocap train``).

    A skops file is loaded without running code: it may hold the types skops
    trusts (numpy, scipy, scikit-learn, Python's own) and the classes of this
    package; any other type is refused. A joblib or pickle file runs whatever
    code it holds when loaded, so it is loaded only with ``allow_pickle=True``:
    load only a file from someone you trust.

    Parameters
    ----------
    path : str or path-like
        A skops file (recognised by its content, a zip archive) or a joblib pickle.
    allow_pickle : bool, default=False
        Load a joblib or pickle file. Off by default because that runs code.

    Returns
    -------
    model : object

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ValueError
        If a skops file names a type that is not trusted (the message lists
        them), if ``path`` is a pickle and ``allow_pickle`` is false, or if it
        is neither format.

    Warns
    -----
    ModelVersionWarning
        When the model was saved with other versions of sklearn-mocap,
        scikit-learn or numpy.
    """
    import joblib

    path = Path(os.fspath(path))
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such model file")
    if zipfile.is_zipfile(path):
        import skops.io
        from skops.io.exceptions import UntrustedTypesFoundException

        try:
            named = skops.io.get_untrusted_types(file=path)
            model = skops.io.load(path, trusted=_own_classes(named))
        except UntrustedTypesFoundException:
            refused = sorted(set(named) - set(_own_classes(named)))
            raise ValueError(
                f"{path}: refusing to load this skops file: it names types that are neither this package's "
                f"nor trusted by skops: {', '.join(refused)}. A model saved by sklearn-mocap holds none; "
                "this file may be crafted to run code."
            ) from None
        except Exception as exc:  # skops raises many kinds on a zip that is not one of its files
            raise ValueError(f"{path}: not a model file saved by sklearn-mocap ({exc.__class__.__name__}: {exc})") from None
        return _swap_tables(model, {}, to_records=False)
    if not allow_pickle:
        raise ValueError(
            f"{path}: a joblib/pickle model file runs whatever code it holds when loaded; "
            f"{_spell('allow_pickle=True')} only if it comes from someone you trust (or save models as .skops)."
        )
    try:
        return joblib.load(path)
    except Exception as exc:  # joblib raises many kinds on a file that is not one of its pickles
        raise ValueError(f"{path}: not a model file saved by sklearn-mocap ({exc.__class__.__name__})") from None
