"""The scenarios as data: the report's tests, the 2019-derived files, faults and the room's look."""
