import pytest

from missionbot.drivers.can_spec import CanSpecError, parse_can_spec


@pytest.mark.parametrize("text,interface,channel,bitrate", [
    ("sim", "sim", None, 500000),
    ("virtual:bench", "virtual", "bench", 500000),
    ("slcan:/dev/pts/3@500000", "slcan", "/dev/pts/3", 500000),
    ("socketcan:can0", "socketcan", "can0", 500000),
    ("ixxat:0", "ixxat", 0, 500000),
    ("pcan:PCAN_USBBUS1@250000", "pcan", "PCAN_USBBUS1", 250000),
    ("kvaser:0", "kvaser", 0, 500000),
])
def test_good_specs(text, interface, channel, bitrate):
    spec = parse_can_spec(text)
    assert (spec.interface, spec.channel, spec.bitrate) == (interface, channel, bitrate)


@pytest.mark.parametrize("text,message", [
    ("can0", "expected 'sim'"),
    ("bogus:0", "unknown interface"),
    ("slcan:/dev/ttyACM0@fast", "not a number"),
    ("socketcan:", "no channel"),
    ("kvaser:first", "channel number"),
    ("udp_multicast:239.0.0.1", "loopback"),
])
def test_bad_specs(text, message):
    with pytest.raises(CanSpecError, match=message):
        parse_can_spec(text)
