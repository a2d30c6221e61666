"""The gate service: candidates from the evolution, validation in the chain of engines
(in its own thread, on the validator pools, so evolution never waits), operator
decisions, execution tickets, and the outcomes the robot reports."""

from __future__ import annotations

import contextlib
import logging
import queue
import threading
import time
from collections.abc import Callable
from typing import Any

from evolver.gate.elites import add_elites, elites_to_offer
from evolver.gate.posture_grant import grant_posture
from evolver.gate.tables import Candidate, GateStore
from evolver.gate.validation import Validation
from evolver.pool.scheduler import PoolStopped, WorkerPool
from evolver.store import RunStore
from models.gate import ramp
from models.gate.lifecycle import OUTCOMES, GateError
from models.gate.speeds import refuse_speed
from models.gate.tickets import PostureTicket, Ticket, sign
from models.motion import genome
from models.motion.keyframes import Motion
from models.motion.speed import Playback
from models.runconfig import RunConfig
from models.vocab import CandidateState, ExecutionState, Verdict
from models.wire.attested import OutcomeAck, TicketCheck, TicketStanding
from models.wire.candidates import ApproveRequest, CandidateView, robot_ramp
from models.wire.posture import PostureTicketRequest
from models.wire.robot_protocol import Outcome
from models.wire.telemetry import Progress
from runtime.inbox import consume

log = logging.getLogger("evolver.gate")


class Gate:
    def __init__(
        self,
        store: RunStore,
        config: RunConfig,
        run_id: str,
        key: bytes,
        pools: dict[str, WorkerPool],
        publish: Callable[[CandidateView], None] | None = None,
    ) -> None:
        self.candidates = GateStore(store)
        self._store = store
        self.config, self.run_id, self._key, self._pools = config, run_id, key, pools
        self._publish = publish
        self._queue: queue.Queue[str] = queue.Queue()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._episode_s = config.sim_settings().episode_s
        self._validation = Validation(self.candidates, store, config, pools, self._stop)

    # --- candidates ----------------------------------------------------------------

    def consider(self, p: Progress) -> None:
        """Evolution hook: a generation's best that reaches the threshold becomes a
        candidate, once per genome; in generation 0, so does every seed that reaches it
        (genomes evolved earlier: the gate judges them while evolution goes on)."""
        if p.generation == 0 and self.config.seeds:
            _, fitness = self._store.checkpoint_fitness(0)
            for seed, f in zip(
                self.config.seeds, fitness if fitness is not None else (), strict=False
            ):
                self._offer(seed, 0, float(f))
        self._offer(p.best_genome, p.generation, p.best)

    def _offer(self, genome_hex: str, generation: int, fitness: float) -> None:
        if fitness < self.config.gate.threshold:
            return
        motion = self.motion_of(genome_hex)
        cid = f"c{generation:04d}-{motion.content_hash()[:8]}"
        if self.candidates.add(cid, genome_hex, motion.content_hash(), generation, fitness):
            log.info("candidate %s (generation %d, fitness %.0f)", cid, generation, fitness)
            self._changed(cid)
            self._queue.put(cid)

    def offer_elites(self) -> int:
        """Once evolution has ended: the repertoire's best elites at or above the threshold
        (at most ``[gate] elites``) become candidates, queued for validation like the
        generations' bests. Returns how many were new (an elite offered before stays)."""
        top = self.config.gate.elites
        if top == 0:
            return 0
        log.info("building the repertoire to offer its best %d elites", top)
        picked, below = elites_to_offer(self._store, self.config, top)
        added = add_elites(self._store, self.candidates, self.config, picked)
        for cid in added:
            self._changed(cid)
            self._queue.put(cid)
        log.info(
            "repertoire: %d new candidates of %d elites at or above the threshold (%d below it)",
            len(added),
            len(picked),
            below,
        )
        return len(added)

    def motion_of(self, genome_hex: str) -> Motion:
        return genome.decode(genome.from_hex(genome_hex), self.config.genome)

    def view(self, c: Candidate) -> CandidateView:
        return CandidateView(
            id=c.id,
            state=CandidateState(c.state),
            verdict=None if c.verdict is None else Verdict(c.verdict),
            reason=c.reason or "",
            generation=c.generation,
            fitness=c.fitness,
            genome=c.genome,
            motion_hash=c.motion_hash,
            speeds=self.candidates.speeds(c.id),
            trials=self.candidates.trials(c.id),
            executions=self.candidates.executions(c.id),
            history=self.candidates.history(c.id),
        )

    def listing(self) -> list[CandidateView]:
        return [self.view(c) for c in self.candidates.all()]

    def _changed(self, cid: str) -> None:
        if self._publish is not None:
            c = self.candidates.get(cid)
            if c is not None:
                self._publish(self.view(c))

    def _move(self, cid: str, to: str, cause: str, actor: str, **kw: Any) -> Candidate:
        c = self.candidates.transition(cid, to, cause, actor, **kw)
        self._changed(cid)
        return c

    # --- validation ----------------------------------------------------------------

    def start(self) -> None:
        """Validate, in the background, every candidate not yet through the gate."""
        for c in self.candidates.all():
            if c.state in (CandidateState.EVOLVED, CandidateState.VALIDATING):
                self._queue.put(c.id)
        self._thread = threading.Thread(target=self._run, name="gate-validation", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        def validate(cid: str) -> None:
            try:
                self.validate(cid)
            except PoolStopped:
                raise
            except Exception:  # one bad candidate must not end validation
                log.exception("validation of %s failed", cid)

        with contextlib.suppress(PoolStopped):
            consume(self._queue, self._stop, validate)

    def drain(self, timeout: float) -> bool:
        """Wait until every queued candidate is validated (for the end of a run)."""
        deadline = threading.Event()
        timer = threading.Timer(timeout, deadline.set)
        timer.start()
        try:
            while not deadline.is_set():
                if self._queue.empty() and not any(
                    c.state in (CandidateState.EVOLVED, CandidateState.VALIDATING)
                    for c in self.candidates.all()
                ):
                    return True
                deadline.wait(0.1)
            return False
        finally:
            timer.cancel()

    def validate(self, cid: str, actor: str = "evolver") -> Candidate:
        """Validate ``cid`` (:meth:`evolver.gate.validation.Validation.judge`): evolved,
        then validating, then its verdict; a candidate past validation is left as it is."""
        c = self.candidates.get(cid)
        if c is None:
            raise GateError(f"no candidate {cid!r}")
        if c.state == CandidateState.EVOLVED:
            c = self._move(cid, CandidateState.VALIDATING, "validation started", actor)
        elif c.state != CandidateState.VALIDATING:
            return c
        verdict, reason = self._validation.judge(c, self.motion_of(c.genome))
        return self._move(cid, verdict, reason, actor, verdict=verdict)

    # --- operator decisions --------------------------------------------------------

    def approve(self, request: ApproveRequest) -> tuple[Ticket, Motion, CandidateView]:
        if request.speed > self.config.gate.max_speed:
            raise GateError(
                f"speed {request.speed} is above the gate's maximum {self.config.gate.max_speed}"
            )
        c = self.candidates.get(request.candidate)
        if c is None:
            raise GateError(f"no candidate {request.candidate!r}")
        refuse_speed(self.candidates.speeds(c.id), request.speed)
        why = ramp.refusal(self.ramp(c.id, request.robot), request.speed, request.robot)
        if why is not None:
            raise GateError(why)
        c = self._move(
            c.id,
            CandidateState.APPROVED,
            f"approved for {request.target} ({request.robot}) at speed {request.speed}",
            request.operator,
        )
        ticket = sign(
            self._key,
            c.motion_hash,
            c.id,
            request.target,
            Playback(self._episode_s, request.speed, self.config.gate.settle_s),
            robot=request.robot,
            run=self.run_id,
            ttl_s=self.config.gate.ticket_ttl_s,
        )
        self.candidates.put_ticket(ticket, request.operator)
        return ticket, self.motion_of(c.genome), self.view(c)

    def ticket_standing(self, nonce: str, robot: str) -> str | None:
        """Why the ticket ``nonce`` no longer lets ``robot`` move (None: it stands). A
        bridge asks right before the robot moves: a rejection, a re-validation or a fall
        takes every outstanding ticket of the candidate back, at once and for good."""
        t = self.candidates.ticket(nonce)
        if t is None:
            return f"run {self.run_id} never issued this ticket"
        if t.robot != robot:
            return f"the ticket was issued for robot {t.robot!r}, not {robot!r}"
        if t.revoked is not None:
            return f"the ticket was taken back: {t.revoked}"
        if t.expires <= time.time():
            return "the ticket has expired"
        return None

    def ramp(self, cid: str, robot: str) -> ramp.RampPosition | None:
        """Where ``cid`` stands on ``robot``'s speed ramp ("": any robot, so the first step)."""
        return robot_ramp(
            self.config.gate.ramp,
            self.candidates.speeds(cid),
            self.candidates.executions(cid),
            robot,
        )

    def reject(self, cid: str, reason: str, actor: str) -> Candidate:
        """Reject ``cid``; its outstanding tickets are taken back first (even if the
        rejection itself is refused: the operator meant it not to run)."""
        self._revoke(cid, f"{actor} rejected {cid}")
        return self._move(cid, CandidateState.REJECTED, reason or "rejected by the operator", actor)

    def revalidate(self, cid: str, actor: str) -> Candidate:
        self._revoke(cid, f"{actor} sent {cid} back to validation")
        c = self._move(
            cid, CandidateState.VALIDATING, "re-validation requested", actor, clear_verdict=True
        )
        self.candidates.clear_trials(cid)
        self._queue.put(cid)
        return c

    def posture_ticket(self, request: PostureTicketRequest) -> PostureTicket:
        """A ticket for one posture command, signed with the run's key and audited."""
        return grant_posture(self._key, self._store, request)

    # --- outcomes --------------------------------------------------------------------

    def answer_check(self, check: TicketCheck, refusal: str | None) -> TicketStanding:
        return TicketStanding.answer(self._key, check, refusal)

    def acknowledgement(self, robot: str, execution: str) -> OutcomeAck:
        return OutcomeAck.of(self._key, robot, execution)

    def _revoke(self, cid: str, why: str) -> None:
        taken = self.candidates.revoke_tickets(cid, why)
        if taken:
            log.info("%s: %d outstanding ticket(s) taken back (%s)", cid, taken, why)

    def record_outcome(self, o: Outcome, robot: str) -> str | None:
        """An execution's progress (``running``) or end (``transferred``, ``fell``,
        ``aborted``) as the bridge of ``robot`` reported it on its own key. Returns the
        execution's state as stored, or None if the outcome was ignored: one naming another
        robot, or a ticket this gate did not issue for this robot, candidate, target and
        speed, or one another execution already ran on. A stored final state stays (a late
        repeat changes nothing); a fall takes the candidate's outstanding tickets back."""
        why = self._untrusted(o, robot)
        if why is not None:
            log.warning("outcome %s on %s ignored: %s", o.execution, robot, why)
            return None
        summary = o.summary.to_dict() | {
            "reason": o.reason,
            "progress": o.progress,
            "ticket": o.ticket,
        }
        changed = self.candidates.put_execution(
            o.execution, o.candidate, robot, o.target, o.speed, o.state, summary
        )
        stored = self.candidates.execution_state(o.execution)
        if not changed:
            return stored
        candidate, state = o.candidate, o.state
        c = self.candidates.get(candidate)
        cause = f"{robot} {o.execution}: {state}"
        if state == ExecutionState.FELL:
            self._revoke(candidate, f"{candidate} fell on {robot} at speed {o.speed:g}")
        if c is None:
            return stored
        if state == ExecutionState.RUNNING and c.state == CandidateState.APPROVED:
            self._move(candidate, CandidateState.EXECUTING, cause, "bridge")
        elif state in OUTCOMES:
            if c.state == CandidateState.APPROVED:
                self._move(
                    candidate, CandidateState.EXECUTING, f"{robot} {o.execution}: started", "bridge"
                )
            now = self.candidates.get(candidate)
            if now is not None and now.state == CandidateState.EXECUTING:
                self._move(candidate, state, cause, "bridge")
        return stored

    def _untrusted(self, o: Outcome, robot: str) -> str | None:
        """Why an outcome must not be believed (None: it may)."""
        if o.robot != robot:
            return f"it names robot {o.robot!r} but came on {robot!r}'s key"
        t = self.candidates.ticket(o.ticket)
        if t is None:
            return f"it names a ticket this gate never issued ({o.ticket[:12] or 'none'})"
        issued = (t.candidate, t.robot, t.target)
        if issued != (o.candidate, robot, o.target) or abs(t.speed - o.speed) > 1e-6:
            return (
                f"its ticket was issued for {t.candidate} on {t.robot} ({t.target}) at "
                f"{t.speed:g}, not {o.candidate} on {robot} ({o.target}) at {o.speed:g}"
            )
        other = self.candidates.execution_of_ticket(o.ticket)
        if other not in (None, o.execution):
            return f"its ticket already ran as execution {other}"
        return None

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5)
