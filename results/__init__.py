"""Reading run directories and turning them into the comparison table and plots (compare.py)."""


class CompareError(ValueError):
    """Nothing comparable was given: the message says what is wrong and what is expected."""
