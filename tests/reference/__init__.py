"""The readable reference rtNEAT: the dict-based implementation over `Genome` objects.

Not shipped. It is the oracle the differential tests compare the compiled core against, whole
run by whole run and operator by operator, bit for bit: the same random draws in the same order
and the same floating-point operations.
"""
