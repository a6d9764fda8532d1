"""The one error of the bag readers (its own module: every reader module raises it)."""


class BagError(Exception):
    """A bag that cannot be analysed; the message is one line meant for the user."""
