"""Two rigs in two namespaces of one ROS domain (issue 22): each its own plant, disturbance,
controller and recorder, at the same time, none hearing the other; each bag is its own rig's run."""
from __future__ import annotations

import threading

import pytest

from uarm_control import contract
from uarm_control.experiment import run_without_ros
from uarm_control.harness.config import experiment_parameters
from uarm_control.harness.domain import private_domain
from uarm_control.harness.inprocess import RecorderFactory, RunSpec, run_experiment
from uarm_control.harness.selfcheck import differences
from uarm_control.recording.metadata import read_custom_data
from uarm_control.scoring.bagdata import experiment_window, load_run

#: Each rig's namespace and disturbance: different, so a rig that heard the other would differ from its own run.
RIGS = {"/rig1": "none", "/rig2": "td1"}


def _bag_topics(bag) -> dict[str, str]:
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        return {c.topic: c.msgtype for c in reader.connections}


@pytest.mark.timeout(600)
def test_two_rigs_in_two_namespaces_of_one_domain_run_apart(tmp_path):
    parameters = {ns: experiment_parameters(contract.COMPUTED_TORQUE, profile, rig="calibrated")
                  for ns, profile in RIGS.items()}
    recorders = {ns: RecorderFactory(tmp_path / ns.strip("/"), controller=contract.COMPUTED_TORQUE,
                                     disturbance=profile, namespace=ns) for ns, profile in RIGS.items()}
    outcomes: dict[str, object] = {}
    errors: list[BaseException] = []

    def run(ns: str, domain: int) -> None:
        try:
            outcomes[ns] = run_experiment(RunSpec(parameters[ns], namespace=ns), domain_id=domain,
                                          extra_nodes=[recorders[ns]], quiet=True)
        except BaseException as error:  # noqa: BLE001 - reported by the test thread
            errors.append(error)

    with private_domain() as domain:  # one domain, two rigs at once
        threads = [threading.Thread(target=run, args=(ns, domain)) for ns in RIGS]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
    assert not errors, errors
    for ns, profile in RIGS.items():
        bag = tmp_path / ns.strip("/")
        topics = _bag_topics(bag)
        # the rig's contract topics under its namespace, /diagnostics global; /clock not recorded by default
        expected = {contract.resolve(name, ns): msgtype for name, msgtype in contract.TOPIC_TYPES.items()
                    if name != contract.CLOCK}
        assert topics == expected
        assert outcomes[ns].final_phase == contract.Phase.DONE  # type: ignore[attr-defined]
        assert read_custom_data(bag)["disturbance"] == profile
        # the run is bit for bit the rig's own run without ROS: nothing of the other rig reached it
        nodes = experiment_window(load_run(bag, need_phase=True))
        direct = experiment_window(run_without_ros(parameters[ns]).run_data())
        assert differences(direct, nodes) == [], ns
        # one /joint_states per step (re-published states not repeated), in one storage file
        assert nodes.stamps_ns.size == direct.stamps_ns.size
        assert len(list(bag.glob("*.db3"))) == 1
