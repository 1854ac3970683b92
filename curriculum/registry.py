"""One way to register a named piece (a promotion rule, a task sampler): a decorator that files
the class in its table under the name a stage's config uses, so adding one touches one file."""
from typing import Callable, Dict


def registrar(table: Dict[str, type]) -> Callable[[str], Callable[[type], type]]:
    def register(name: str):
        def wrap(cls):
            cls.name = name
            table[name] = cls
            return cls
        return wrap
    return register
