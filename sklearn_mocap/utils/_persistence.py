"""Loading estimators pickled by an older version of the package."""


class ParametersAddedLaterMixin:
    """Load an estimator pickled before some of its parameters existed, with the behaviour it had then.

    A class lists those parameters in ``_parameters_added_later``: name ->
    the value that does what its older models did.
    """

    _parameters_added_later: dict = {}

    def __setstate__(self, state):
        for name, default in self._parameters_added_later.items():
            state.setdefault(name, default)
        super().__setstate__(state)


class ModelVersionWarning(UserWarning):
    """A saved model is loaded by other versions of sklearn-mocap, scikit-learn or numpy than saved it.

    Its behaviour may differ from what it did when it was saved; refit it where
    that matters (the message names the versions).
    """


def _versions() -> dict:
    """The versions that decide what a fitted model does: the package, scikit-learn, numpy."""
    import numpy
    import sklearn

    from .. import __version__

    return {"sklearn-mocap": __version__, "scikit-learn": sklearn.__version__, "numpy": numpy.__version__}


class VersionStampMixin:
    """Record the package, scikit-learn and numpy versions when an estimator is saved; warn on load when they differ.

    The versions are kept in ``_sklearn_mocap_versions`` (saved with every
    pickle, joblib or skops file); a model saved before they were recorded
    warns too, with the versions unknown.
    """

    def __getstate__(self):
        return {**super().__getstate__(), "_sklearn_mocap_versions": _versions()}

    def __setstate__(self, state):
        import warnings

        saved = state.get("_sklearn_mocap_versions")
        now = _versions()
        if saved != now:
            if saved is None:
                what = "by a version of sklearn-mocap that did not record its versions"
            else:
                what = "with " + ", ".join(
                    f"{name} {saved.get(name, 'unknown')}" for name in now if saved.get(name) != now[name]
                )
            warnings.warn(
                f"This {type(self).__name__} was saved {what}; it is loaded with "
                + ", ".join(f"{name} {version}" for name, version in now.items())
                + ". It may label differently than it did: refit it where that matters.",
                ModelVersionWarning,
                stacklevel=2,
            )
        super().__setstate__(state)
