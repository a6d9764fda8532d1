"""Each test session (and each parallel trial) gets a ROS domain no one else holds."""
import os

from pneu_twin.domain import FIRST_DOMAIN_ID, LAST_DOMAIN_ID, claim_domain


def test_session_domain_is_exported(ros_domain):
    assert os.environ['ROS_DOMAIN_ID'] == str(ros_domain.domain_id)
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'


def test_claims_are_exclusive_until_released(tmp_path):
    first = claim_domain(tmp_path)
    second = claim_domain(tmp_path)
    assert first.domain_id != second.domain_id
    assert FIRST_DOMAIN_ID <= first.domain_id <= LAST_DOMAIN_ID
    taken = first.domain_id
    first.release()
    leases = [claim_domain(tmp_path) for _ in range(LAST_DOMAIN_ID - FIRST_DOMAIN_ID)]
    assert taken in {lease.domain_id for lease in leases}
    for lease in leases + [second]:
        lease.release()
