"""Seed 004 (Axelsson et al.): the uncertain flexible-joint model, its generalized plant
(``augw(G, [W_P; M_S], W_u, W_T)``) and the LMI synthesis of problems (14)/(22).

* :mod:`.plant` — eq. 18 linearisation, ``k(δ) = k + k̄δ`` with rank-one ``L δ R`` (eqs. 19, 24),
  the weights of eq. 23 and the generalized plant;
* :mod:`.lmi` — (14c)/(22) with the robust-stability LMI (14d), common Lyapunov matrix, by the
  change of variables of Scherer, Gahinet & Chilali (1997), solved with cvxpy on the synthesis
  plant (measurement filtered by ``W_P``'s slow factor ``W_I``; ``K = K̃ W_I``).
"""
from .lmi import FORMULATIONS, LmiInfeasibleError, LmiRecoveryError, LmiResult, lmi_hinf_synthesis
from .plant import (
                    GeneralizedPlant004,
                    JointParameters,
                    StiffnessUncertainty,
                    SynthesisPlant004,
                    Weights,
                    generalized_plant,
                    linearized_joint,
                    split_performance_weight,
                    synthesis_plant,
                    uncertain_joint,
)

__all__ = ["FORMULATIONS", "LmiInfeasibleError", "LmiRecoveryError", "LmiResult", "lmi_hinf_synthesis",
           "GeneralizedPlant004", "JointParameters", "StiffnessUncertainty", "SynthesisPlant004", "Weights",
           "generalized_plant", "linearized_joint", "split_performance_weight", "synthesis_plant",
           "uncertain_joint"]
