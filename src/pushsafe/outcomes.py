"""One outcome vocabulary for the simulator, every sweep backend and planning.

:class:`EpisodeOutcome` says how one push ended (each value carries a sentence
for the user); :class:`Outcome` is what a campaign records for a case
(``success`` / ``failed`` / ``aborted``), whoever flew it: a person at the rig,
the simulator, a replay. :meth:`EpisodeOutcome.to_outcome` maps one to the other.
``aborted`` is a guarded push that the run-time guard stopped before any rotor
saturated (:mod:`pushsafe.sim.guard`): neither a success nor a failure.
"""

from __future__ import annotations

from enum import StrEnum

__all__ = ["OUTCOME_WORDS", "EpisodeOutcome", "Outcome"]


class Outcome(StrEnum):
    """What happened when a case was flown."""

    SUCCESS = "success"
    FAILED = "failed"
    ABORTED = "aborted"

    @property
    def failed(self) -> bool:
        """True for :attr:`FAILED` (what the stop rule acts on)."""
        return self is Outcome.FAILED


#: The outcome words a record may carry, for messages.
OUTCOME_WORDS = ", ".join(o.value for o in Outcome)


class EpisodeOutcome(StrEnum):
    """How an episode ended; each value carries a sentence (:attr:`message`)."""

    SUCCESS = "success"
    ROTOR_SATURATION = "rotor saturation"
    CONTACT_LOST = "contact lost"
    TIP_SLIP = "tip slip"
    TIP_OFF_BOARD = "tip off board"
    CRASH = "crash"
    DIVERGENCE = "divergence"
    NOT_SETTLED = "not settled"
    ABORTED = "aborted"

    @property
    def message(self) -> str:
        """A sentence for the user."""
        return _MESSAGES[self]

    @property
    def ok(self) -> bool:
        """True for :attr:`SUCCESS`."""
        return self is EpisodeOutcome.SUCCESS

    def to_outcome(self) -> Outcome:
        """The campaign's word: success, aborted (the guard stopped it), else failed."""
        if self is EpisodeOutcome.ABORTED:
            return Outcome.ABORTED
        return Outcome.SUCCESS if self.ok else Outcome.FAILED


_MESSAGES = {
    EpisodeOutcome.SUCCESS: "the push settled in quasi-static equilibrium and held",
    EpisodeOutcome.ROTOR_SATURATION: "a rotor command stayed beyond its thrust limit",
    EpisodeOutcome.CONTACT_LOST: "the tip lost contact with the board",
    EpisodeOutcome.TIP_SLIP: "the tip slipped along the board",
    EpisodeOutcome.TIP_OFF_BOARD: "the tip slid off the edge of the board",
    EpisodeOutcome.CRASH: "the frame, a propeller or the link hit the board",
    EpisodeOutcome.DIVERGENCE: "the simulation diverged (non-finite or runaway state)",
    EpisodeOutcome.NOT_SETTLED: "the push did not settle within the episode",
    EpisodeOutcome.ABORTED: (
        "the guard stopped the push: a rotor command reached the abort level, "
        "and the vehicle backed off before any rotor saturated"
    ),
}
