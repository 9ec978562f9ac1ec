"""Argument types shared by the numpy peers."""

import argparse


def int_in(low, high):
    """An argparse type: an integer in low..=high, or a one-line error naming the range."""

    def parse(text):
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer in {low}..={high}")
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"{value} is not in {low}..={high}")
        return value

    return parse
