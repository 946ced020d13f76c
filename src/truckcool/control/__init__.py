"""Controllers of the radiator fan and the coolant pump behind one interface.

Owns the controller interface (:mod:`.base`) and its implementations: the rule-based controller
of Table 10, the two PI loops of Table 11, and the NMPC of Eqs. 35-36.
"""

from truckcool.control.base import DISTURBANCE_NAMES, Command, Controller, Measurement
from truckcool.control.pi import PIController, PISettings
from truckcool.control.rule_based import RuleBasedController, RuleBasedSettings

__all__ = ["Command", "Controller", "Measurement", "DISTURBANCE_NAMES", "PIController",
           "PISettings", "RuleBasedController", "RuleBasedSettings"]
