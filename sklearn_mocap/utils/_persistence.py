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
