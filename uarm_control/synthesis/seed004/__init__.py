"""Seed 004 (Axelsson et al.): the uncertain flexible-joint model, its generalized plant
(``augw(G, [W_P; M_S], W_u, W_T)``) and the LMI synthesis of problems (14)/(22).

* :mod:`.plant` — eq. 18 linearisation, ``k(δ) = k + k̄δ`` with rank-one ``L δ R`` (eqs. 19, 24),
  the weights of eq. 23 and the generalized plant;
* :mod:`.lmi` — (14c)/(22) with the robust-stability LMI (14d), common Lyapunov matrix, by the
  change of variables of Scherer, Gahinet & Chilali (1997), solved with cvxpy.
"""
from .lmi import FORMULATIONS, LmiInfeasibleError, LmiResult, lmi_hinf_synthesis
from .plant import (
                    GeneralizedPlant004,
                    JointParameters,
                    StiffnessUncertainty,
                    Weights,
                    generalized_plant,
                    input_weighted_plant,
                    linearized_joint,
                    uncertain_joint,
)

__all__ = ["FORMULATIONS", "LmiInfeasibleError", "LmiResult", "lmi_hinf_synthesis",
           "GeneralizedPlant004", "JointParameters", "StiffnessUncertainty", "Weights",
           "generalized_plant", "input_weighted_plant", "linearized_joint", "uncertain_joint"]
