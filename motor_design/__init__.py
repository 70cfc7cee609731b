"""Design of the P4 rear-axle electric machine (seed chapter 3).

Glossary (the same name for the same quantity everywhere; SI inside):

- ``speed_mech`` / ``speed`` [rad/s] motor shaft speed, ``speed_elec = p * speed_mech``
- ``i_d``, ``i_q`` [A] peak phase current in the amplitude-invariant dq frame
- ``psi_m`` [Wb] peak magnet flux linkage of one phase; ``L_d``, ``L_q`` [H] synchronous
  inductances in the same frame (seed-guide erratum 7 converts the seed's power-invariant ones)
- ``R_s`` [Ohm] phase resistance; ``V_max`` [V] peak phase voltage available
- ``T_em`` / ``torque`` [N m]; ``p_loss_copper``, ``p_loss_iron`` [W]
- geometry names follow the seed's Fig 3.9 (``R_ro``, ``R_si``, ``R_sb``, ``R_so``, ``w_tb``...)
"""

__version__ = "0.1.0"
