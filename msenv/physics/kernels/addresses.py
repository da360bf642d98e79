"""Calling a compiled function through its address instead of linking its code into the caller.

numba optimizes a function's LLVM module again, with the code of every function it calls, at
each level of calls that links it: a large function three levels down is optimized four
times at its first compile. A function compiled on its own and called at its address (a
number that the caller gets at run time, in an array) is optimized once. The cost is the call
itself, which LLVM can no longer inline: worth it for large stages called a few times per
substep (the contact stage and its walks), not for small helpers in inner loops.

An address holds for the process that compiled (or loaded from numba's cache) the function:
whoever keeps one asks for it again after a copy or an unpickling.
"""

from __future__ import annotations

from llvmlite import ir
from numba import errors, types
from numba.core import cgutils
from numba.core.callconv import excinfo_t
from numba.extending import intrinsic


DEFERRED: dict = {}
"""In the helper process of msenv.physics.precompile only: callee name -> the argument types
the process that steps the scene compiles it for meanwhile (contact.contact_signatures). The
helper compiles the kernel for numba's disk cache before the callee, and call_at takes a
call with exactly those types as compiled. Everywhere else (empty) a caller compiles only
after its callee, which call_at checks."""


def address_of(dispatcher, signature: tuple) -> int:
    """The address of `dispatcher` (an njit function returning nothing, best compiled without
    the wrapper for calls from Python: layout.INNER) compiled, or loaded from numba's cache,
    for exactly the argument types `signature`."""
    dispatcher.compile(signature)
    compiled = dispatcher.overloads[signature]
    return compiled.library.get_pointer_to_function(compiled.fndesc.llvm_func_name)


def call_at(dispatcher):
    """An intrinsic `call(address, args)` that calls `dispatcher(*args)` (args: a tuple), its
    code compiled for args' types (address_of's), at `address` (a uint64), with numba's
    calling convention.

    The caller compiles only if `dispatcher` was compiled for exactly these types (else the
    call would read its arguments wrongly): a TypingError names both. Whoever compiles the
    caller compiles the callee first (address_of). The callee must raise nothing (no checks,
    numpy's error model), as the kernels do: its status is not looked at."""
    name = dispatcher.py_func.__name__

    def call(typingctx, address, args):
        argtys = tuple(args.types)
        if argtys not in dispatcher.overloads and DEFERRED.get(name) != argtys:
            raise errors.TypingError(
                f"{name} is not compiled for the kernel's argument types {argtys} (only for "
                f"{list(dispatcher.overloads)}): compile it (addresses.address_of) before the "
                f"kernel that calls it")

        def codegen(context, builder, signature, llargs):
            call_conv = context.call_conv
            function_type = call_conv.get_function_type(types.none, argtys)
            callee = builder.inttoptr(llargs[0], function_type.as_pointer())
            result_type = call_conv.get_return_type(types.none).pointee
            result = cgutils.alloca_once(builder, result_type)
            builder.store(cgutils.get_null_value(result_type), result)
            exception = cgutils.alloca_once(builder, ir.PointerType(excinfo_t))
            values = [builder.extract_value(llargs[1], i) for i in range(len(argtys))]
            flat = call_conv._get_arg_packer(argtys).as_arguments(builder, values)
            builder.call(callee, [result, exception, *flat])
            return context.get_dummy_value()
        return types.none(address, args), codegen
    call.__name__ = call.__qualname__ = f"call_{name}"  # one intrinsic per callee
    return intrinsic(call)
