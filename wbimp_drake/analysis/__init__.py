"""What the closed loop does: poles and verdicts, pole maps, a run's energy and TCP error."""
