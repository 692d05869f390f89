"""`unopush models list|show NAME|rm NAME [--store DIR]`: the service's model store, over Zenoh, or with
``--store`` a store folder read directly (list and show; a study's ``--store``, no service needed).
``show`` adds how far the model's Gamma and Gamma^-1 agree (``check``: core/model_check.py)."""

from __future__ import annotations

import json
from pathlib import Path

from unopush.client.common import EXIT_FAILED, EXIT_OK, Output, parser, run_client
from unopush.core.gp import PushModels
from unopush.core.model_check import WRONG_DIRECTION_DEG, inverse_consistency
from unopush.errors import ModelError, UnoPushError
from unopush.protocol import ModelIndex, ModelReply
from unopush.service.model_store import ModelStore


class _StoreFolder:
    """A model store folder read directly, answering as the client's ``models()`` and ``model(name)``."""

    def __init__(self, root: Path):
        if not root.is_dir():
            raise ModelError(f"no model store folder {str(root)!r}")
        self.store = ModelStore(root)

    def models(self):
        return self.store.list()

    def model(self, name: str) -> ModelReply:
        summary, model = self.store.load(name)
        return ModelReply(summary=summary, model=model)


def _check(reply: ModelReply) -> dict | None:
    """The stored model's Gamma / Gamma^-1 agreement (core/model_check.py), None if it cannot be read."""
    try:
        return inverse_consistency(PushModels.from_dict(reply.model)).to_dict()
    except ModelError:
        return None


def _check_line(check: dict | None) -> str:
    if check is None:
        return "inverse check: the model document could not be read"
    return (f"inverse check: Gamma(Gamma^-1(g)) misses the wished direction by {check['median_deg']:.0f} deg "
            f"(median; max {check['max_deg']:.0f}), {check['wrong']}/{check['directions']} directions "
            f"beyond {WRONG_DIRECTION_DEG:.0f} deg")


def main(argv: list[str]) -> int:
    p = parser("unopush models", __doc__)
    p.add_argument("action", choices=["list", "show", "rm"])
    p.add_argument("name", nargs="?")
    p.add_argument("--store", type=Path, help="read this model store folder directly (list, show), not the service")
    args = p.parse_args(argv)
    if args.action != "list" and not args.name:
        p.error(f"models {args.action} needs a NAME")
    if args.store is not None and args.action == "rm":
        p.error("models rm goes through the service (it owns the store); --store only reads")

    def body(client, out) -> int:
        if args.action == "list":
            models = client.models()
            lines = [f"{m.name:<20} {m.object:<6} {m.pushes:4d} pushes  {m.created}  {m.checksum[:19]}"
                     for m in models]
            out.result("\n".join(lines) or "no stored models", ModelIndex(models=models).to_dict())
            return EXIT_OK
        if args.action == "show":
            reply = client.model(args.name)
            check = _check(reply)
            out.result(json.dumps(reply.summary.to_dict(), indent=2) + "\n" + _check_line(check),
                       {**reply.to_dict(), "check": check})
            return EXIT_OK
        removed = client.remove_model(args.name)
        if not removed.removed:
            return out.error(removed.reason or f"model {args.name!r} not removed", "not_removed", EXIT_FAILED,
                             name=args.name)
        out.result("removed", removed.to_dict())
        return EXIT_OK

    if args.store is None:
        return run_client(args, body)
    out = Output(args.json)
    try:
        return body(_StoreFolder(args.store), out)
    except UnoPushError as exc:
        return out.exception(exc)
