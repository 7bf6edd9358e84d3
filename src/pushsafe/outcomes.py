"""One outcome vocabulary for the simulator, every sweep backend and planning.

:class:`EpisodeOutcome` says how one push ended (each value carries a sentence
for the user); :class:`Outcome` is what a campaign records for a case
(``success`` / ``failed``), whoever flew it: a person at the rig, the
simulator, a replay. :meth:`EpisodeOutcome.to_outcome` maps one to the other.
"""

from __future__ import annotations

from enum import StrEnum

__all__ = ["EpisodeOutcome", "Outcome"]


class Outcome(StrEnum):
    """What happened when a case was flown."""

    SUCCESS = "success"
    FAILED = "failed"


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

    @property
    def message(self) -> str:
        """A sentence for the user."""
        return _MESSAGES[self]

    @property
    def ok(self) -> bool:
        """True for :attr:`SUCCESS`."""
        return self is EpisodeOutcome.SUCCESS

    def to_outcome(self) -> Outcome:
        """The campaign's word for this ending: success, or failed for every failure reason."""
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
}
