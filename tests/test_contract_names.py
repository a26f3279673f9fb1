"""The ``ttbi-1`` names are written once on each side of the FMU boundary: the master's
contract (``master.fmi.contract``), the vehicle's (``vehicle_fmu.interface``) and the
bridge's (``bridge_fmu.interface``). These tests tie the three together, and the master's
own lists (scenario enumerations, exchange rows, resolved parameters) to them."""
from bridge_fmu import interface as bridge
from master.cosim import exchange
from master.excitation.spectra import available_spectra
from master.fmi import contract
from master.scenario import spec
from master.scenario.resolve import BRIDGE_KEYS
from vehicle_fmu import interface as vehicle
from vehicle_fmu.factory import VEHICLE_TYPES


def test_vehicle_names_are_the_contract():
    assert vehicle.WHEEL_INPUTS == contract.VEHICLE_WHEEL_INPUTS
    assert vehicle.WHEEL_OUTPUTS == contract.VEHICLE_WHEEL_OUTPUTS
    assert vehicle.CAR_OUTPUTS == contract.VEHICLE_CAR_OUTPUTS
    declared = set(vehicle.REAL_PARAMETERS) | set(vehicle.STRING_PARAMETERS) | set(vehicle.INTEGER_PARAMETERS)
    wanted = {n for n, (_, causality) in contract.VEHICLE_SCALARS.items() if causality == "parameter"}
    assert wanted <= declared, wanted - declared


def test_bridge_names_are_the_contract():
    assert bridge.WHEEL_INPUTS == contract.BRIDGE_WHEEL_INPUTS
    assert bridge.WHEEL_OUTPUTS == contract.BRIDGE_WHEEL_OUTPUTS
    assert bridge.SPAN_OUTPUTS == contract.BRIDGE_SPAN_OUTPUTS
    assert set(contract.BRIDGE_SCALARS) <= set(bridge.PARAMETERS), set(contract.BRIDGE_SCALARS) - set(bridge.PARAMETERS)


def test_master_lists_follow_the_contract_and_the_models():
    assert exchange.VEHICLE_ROWS == contract.VEHICLE_WHEEL_OUTPUTS
    assert exchange.RAIL_ROWS == contract.BRIDGE_WHEEL_OUTPUTS
    assert exchange.SPAN_ROWS == contract.BRIDGE_SPAN_OUTPUTS
    assert exchange.CAR_ROWS == contract.VEHICLE_CAR_OUTPUTS
    assert set(BRIDGE_KEYS) <= set(contract.BRIDGE_SCALARS)      # the scenario sets contract names only
    assert tuple(spec.VEHICLE_TYPES) == tuple(VEHICLE_TYPES)
    assert tuple(spec.SPECTRA) == tuple(available_spectra())
    assert set(spec.TRACKS) == set(bridge.TRACKS)
