"""The ground floor: exception types, atomic and checksummed files, refined extrema, rows of polynomials.

Nothing here knows an arm.  :mod:`.deprecation` keeps the import paths of the
release before the layers became packages.
"""
