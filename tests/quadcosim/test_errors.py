"""An error crossing to another process: itself when it pickles, else a RuntimeError naming it."""

import pickle

from quadcosim.errors import InputError, picklable


class _Unpicklable(Exception):
    def __init__(self, message: str, handle: object) -> None:
        super().__init__(message)
        self.handle = handle

    def __reduce__(self):
        raise TypeError("cannot pickle a handle")


def test_an_error_that_pickles_is_itself() -> None:
    error = InputError("campaign.toml: samples must be >= 1, got 0")
    assert picklable(error) is error
    assert str(pickle.loads(pickle.dumps(picklable(error)))) == str(error)


def test_an_error_that_does_not_pickle_is_a_runtime_error_naming_it() -> None:
    crossed = picklable(_Unpicklable("the plot failed", object()))
    assert type(crossed) is RuntimeError
    assert str(crossed) == "_Unpicklable: the plot failed"
    pickle.dumps(crossed)
