"""Rerun logging of every stage (teach, learn, evaluate) and the blueprint that
shows it; ``klfd view``."""
