"""Copies of a setpoint through the splitter's several subscriptions are taken once,
even when they arrive after later setpoints; a repeated setpoint is not a copy."""
from pneu_control.sample_copies import SampleCopies

LATCHED, DEFAULT, BEST_EFFORT = 0, 1, 2


def taken(arrivals):
    copies = SampleCopies()
    return [key for key, route in arrivals if not copies.is_copy(key, route)]


def test_a_late_copy_after_a_later_sample_is_still_a_copy():
    # seen in the graph test under load: 0.1 on one route, NaN, then 0.1's late copy
    assert taken([('0.1', LATCHED), ('nan', LATCHED), ('0.1', DEFAULT), ('nan', DEFAULT),
                  ('0.1', BEST_EFFORT)]) == ['0.1', 'nan']


def test_the_same_content_again_on_the_same_route_is_a_new_sample():
    assert taken([('0.1', BEST_EFFORT), ('0.2', BEST_EFFORT), ('0.1', BEST_EFFORT)]) == \
        ['0.1', '0.2', '0.1']


def test_each_sample_once_per_route_when_all_routes_deliver():
    arrivals = [(k, r) for k in ('0.1', '0.2', '0.1') for r in (LATCHED, DEFAULT, BEST_EFFORT)]
    assert taken(arrivals) == ['0.1', '0.2', '0.1']


def test_memory_is_bounded():
    copies = SampleCopies(memory=2)
    for key in ('a', 'b', 'c'):
        assert not copies.is_copy(key, LATCHED)
    assert not copies.is_copy('a', DEFAULT)    # forgotten: taken as new
    assert copies.is_copy('c', DEFAULT)
