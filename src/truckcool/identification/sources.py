"""Heat loads of a campaign file from their sources, when the file does not give them.

The model needs the loss of one motor ``q_loss_m_w`` and the total auxiliary heat
``q_loss_aux_w``. A bench log may instead carry what they come from; then they are computed
with truckcool's component data (:class:`truckcool.vehicle.ComponentData`: the shipped
surrogate maps unless a caller passes its own), the same relations the drive-cycle pipeline
uses (:func:`truckcool.vehicle.build_disturbances`):

* motor loss from the operating point: ``n_m_rpm`` and ``m_m_nm`` (torque of one motor,
  negative when recuperating) through the motor loss map;
* auxiliary heat = inverters + fuel-cell auxiliaries, each either given
  (``q_loss_inv_w`` of both inverters, ``q_loss_fc_aux_w`` of both fuel-cell systems) or
  computed: n_motors x inverter map at the operating point; n_fc x the auxiliary heat curve
  at the net power per system (``p_fc_w``, all systems together).
"""

from __future__ import annotations

import numpy as np

from truckcool.errors import InputError


def derive_heat_loads(values: dict[str, np.ndarray], path, components=None
                      ) -> tuple[np.ndarray, np.ndarray]:
    """``(q_loss_m_w, q_loss_aux_w)`` from the columns read (canonical units, by quantity).

    Parameters
    ----------
    values : dict
        The columns read, by canonical quantity, canonical units.
    path : str or pathlib.Path
        The campaign file (for error messages).
    components : ComponentData, optional
        Loss maps for operating-point columns (default: the shipped surrogates).

    Returns
    -------
    tuple of numpy.ndarray
        (loss per motor, auxiliary losses), W.
    """
    has_op = "n_m" in values and "m_m" in values
    needs_maps = ("q_loss_m" not in values or ("q_loss_aux" not in values and (
        "q_loss_inv" not in values or "q_loss_fc_aux" not in values)))
    comp = vp = None
    if needs_maps:
        from truckcool.vehicle import ComponentData, VehicleParams  # only when needed

        comp = components or ComponentData.load()
        vp = VehicleParams()

    if "q_loss_m" in values:
        q_m = values["q_loss_m"]
    elif has_op:
        q_m = np.asarray(comp.motor_loss(values["n_m"], values["m_m"]), float)
    else:
        raise InputError("required column 'q_loss_m_w' (loss of one motor) is missing, and "
                         "no operating point 'n_m_rpm' + 'm_m_nm' to compute it from; use "
                         "--map for other names", path=path)

    if "q_loss_aux" in values:
        return q_m, values["q_loss_aux"]
    if "q_loss_inv" in values:
        q_inv = values["q_loss_inv"]
    elif has_op:
        q_inv = vp.n_motors * np.asarray(comp.inverter_loss(values["n_m"], values["m_m"]), float)
    else:
        raise InputError("required column 'q_loss_aux_w' is missing, and its inverter share "
                         "cannot be formed: give 'q_loss_inv_w' or 'n_m_rpm' + 'm_m_nm'",
                         path=path)
    if "q_loss_fc_aux" in values:
        q_fc = values["q_loss_fc_aux"]
    elif "p_fc" in values:
        q_fc = vp.n_fc * np.asarray(comp.fc_aux_heat(values["p_fc"] / vp.n_fc), float)
    else:
        raise InputError("required column 'q_loss_aux_w' is missing, and its fuel-cell share "
                         "cannot be formed: give 'q_loss_fc_aux_w' or 'p_fc_w'", path=path)
    return q_m, q_inv + q_fc
