"""The paper's laws built with CasADi SX.

- :mod:`.expressions`: the whitelisting parser of design-file expressions.
- :mod:`.models`: agent models (1): F_i^q, G_i^q.
- :mod:`.hodo`: the high-order disturbance observer (9)-(14).
"""
