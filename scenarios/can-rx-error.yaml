# One CAN receive error: reported, counted, the adapter reopened; the mission goes on.
faults:
  - {at_s: 5.0, kind: can_rx_error}
