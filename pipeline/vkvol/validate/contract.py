"""A tree's own interface, declared in its `vkvol.toml` (what its host code binds: the push
constant block's members and the descriptor bindings), and each module held to it through its
reflection (`vkvol-runner validate`'s "reflect"), as vkvol's own shaders are held to
vkvol_interface.h:

    [validate.interface]
    push_constant_size = 80           # bytes; a module may leave the block out
    push_constants = [
      { name = "pc.view_proj", offset = 0, size = 64 },
      { name = "pc.time", offset = 64, size = 4 },
    ]
    bindings = [
      { set = 0, binding = 0, kind = "uniform buffer", size = 256 },
      { set = 0, binding = 1, kind = "combined image sampler" },
    ]

A module that declares push constants must declare exactly these members, at these offsets and
sizes (`pc` being the block's instance name); every binding it declares must be one of these,
of the kind named (and, for a buffer with `size`, of that size). A host header can generate the
table with offsetof and sizeof, so that the TOML is checked against it, not copied."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["DescriptorKind", "InterfaceContract", "mismatch"]

DescriptorKind = Literal[
    "storage image", "uniform buffer", "combined image sampler", "storage buffer",
    "sampled image", "sampler", "acceleration structure", "input attachment",
]  # fmt: skip


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class PushMember(_Strict):
    name: str = Field(min_length=1)
    offset: int = Field(ge=0)
    size: int = Field(ge=1)


class Binding(_Strict):
    set: int = Field(default=0, ge=0)
    binding: int = Field(ge=0)
    kind: DescriptorKind
    size: int | None = Field(default=None, ge=1)  # a buffer block's declared size


class InterfaceContract(_Strict):
    push_constant_size: int = Field(default=0, ge=0)
    push_constants: list[PushMember] = Field(default_factory=list)
    bindings: list[Binding] = Field(default_factory=list)


def mismatch(contract: InterfaceContract, reflection: dict[str, Any]) -> str | None:
    """What in a module's reflection disagrees with the contract (the first thing, named with
    its member, offset and size, or its binding), or None."""
    size = reflection["push_constant_size"]
    if size:
        if size != contract.push_constant_size:
            return (
                f"push constant block is {size} bytes, the interface's is "
                f"{contract.push_constant_size}"
            )
        found = {m["name"]: m for m in reflection["push_constants"]}
        for expected in contract.push_constants:
            member = found.get(expected.name)
            if member is None:
                return f"push constant member {expected.name} is missing"
            if member["offset"] != expected.offset or member["size"] != expected.size:
                return (
                    f"push constant member {expected.name} is at offset {member['offset']} "
                    f"with {member['size']} bytes, expected offset {expected.offset} with "
                    f"{expected.size} bytes"
                )
        extra = sorted(set(found) - {m.name for m in contract.push_constants})
        if extra:
            return f"push constant member {extra[0]} is not in the interface"
    expected_bindings = {(b.set, b.binding): b for b in contract.bindings}
    for binding in reflection["bindings"]:
        where = f"set {binding['set']} binding {binding['binding']} ({binding['name']})"
        expected = expected_bindings.get((binding["set"], binding["binding"]))
        if expected is None:
            return f"{where} is not in the interface"
        if expected.kind != binding["kind"]:
            return f"{where} is a {binding['kind']}, expected a {expected.kind}"
        if expected.size is not None and binding["size"] != expected.size:
            return f"{where} is {binding['size']} bytes, expected {expected.size}"
    return None
