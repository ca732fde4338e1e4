"""Taichi's Python front end, without the pure work it repeats.

Every process builds the engine's kernels from Python again before their offline cache can
be looked up (the cache is keyed by that IR), and Taichi's AST transformer redoes pure work
for every inlined call of a ti.func: it reads the function's source again, and it formats a
source excerpt (for a compile error's message) for each of the ~100 000 statements and
expressions of the paper's four-storey kernel, whether an error comes or not. That was half
of the first launch in a process (6.0 s of it, the kernels already in the offline cache);
memoised here, the same text for the same node, it is 3.3 s, and a cold compile is that much
shorter too. Written against taichi 1.7.4 (pyproject pins it): its `_get_tree_and_ctx`
calls `getsourcefile` and `getsourcelines` by the names kernel_impl imports, and every node
passes through `ASTTransformerContext.get_pos_info`.

It adds one loop to Taichi's language, `unrolled`: unrolled (ti.static) in the kernels of
buildings up to UNROLLED_STOREYS, at run time in taller ones.

It also parses a kernel's source once more where CPython 3.11 raises its spurious
"AST constructor recursion depth mismatch" (python/cpython#106905, in threaded programs: seen
once in `make test`, in a cluster worker's Taichi thread parsing the engine's kernel).
"""
import ast
import functools

from taichi.lang import kernel_impl
from taichi.lang.ast import ast_transformer, ast_transformer_utils

_taichi_pos_info = ast_transformer_utils.ASTTransformerContext.get_pos_info
_pos_info: dict = {}


def pos_info(ctx, node) -> str:
    """Taichi's message header for a node: the function's file and line and the source
    excerpt with a caret under the node. It depends only on where the node is (its lines,
    columns and, for a compound statement, where its body starts) and on the function's
    source, which the file, the line offset, the indent and the function's name fix."""
    body = getattr(node, "body", None)
    key = (ctx.file, ctx.lineno_offset, ctx.indent, ctx.func.func.__qualname__,
           type(node).__name__, node.lineno, node.end_lineno, node.col_offset,
           node.end_col_offset, body[0].lineno if isinstance(body, list) and body else None)
    text = _pos_info.get(key)
    if text is None:
        text = _pos_info[key] = _taichi_pos_info(ctx, node)
    return text


class ReparsingAst:
    """kernel_impl's `ast` module (it only calls ast.parse): a SystemError of a recursion
    depth mismatch is CPython's own miscount once the tree is built, so the source is
    parsed again; any other error is raised."""

    def __getattr__(self, name):
        return getattr(ast, name)

    @staticmethod
    def parse(source, *args, **kwargs):
        try:
            return ast.parse(source, *args, **kwargs)
        except SystemError as error:
            if "recursion depth mismatch" not in str(error):
                raise
            return ast.parse(source, *args, **kwargs)


# the most storeys (or modes) whose kernels unroll their loops over them (`unrolled`)
UNROLLED_STOREYS = 8


def unrolled(storeys: int, *span: int):
    """In Taichi code, `for j in unrolled(n, ...)` is `for j in ti.static(range(...))`
    (unrolled, j a compile-time int) in the kernels of buildings of up to UNROLLED_STOREYS
    storeys (or modes) n, and a run-time `for j in range(...)` in taller ones (build_for).
    Unrolled inside a run-time loop, each term's index into a local matrix is a run-time one,
    and Taichi's constant folding takes a pass over the whole kernel for each (it folds the
    index's 0 * rows): at twelve storeys that was half the compile (perf). With these loops at
    run time both twelve-storey kernels compile in 14-17 s against 19-27 s (27.6 s against
    59.6 s in a slow hour), and run 1-2 % slower; at eight storeys run-time products ran FM1
    10 % slower for no shorter compile."""
    raise TypeError("unrolled() is a loop of Taichi code")


# the storeys up to which it unrolls, on the function: build_for serves any engine's
# `unrolled` (analysis.against loads another checkout's kernels beside these)
unrolled.up_to = UNROLLED_STOREYS
_taichi_build_for = ast_transformer.ASTTransformer.build_For


def build_for(ctx, node):
    """Taichi's `for`, and `unrolled` (above) as a static or a run-time loop by its storeys."""
    loop = node.iter
    up_to = (getattr(ctx.global_vars.get(loop.func.id), "up_to", None)
             if isinstance(loop, ast.Call) and isinstance(loop.func, ast.Name) else None)
    if up_to is None:
        return _taichi_build_for(ctx, node)
    storeys, *bounds = [ast_transformer.build_stmt(ctx, arg) for arg in loop.args]
    if not all(isinstance(b, int) for b in (storeys, *bounds)):
        raise TypeError(f"unrolled() takes compile-time ints, not {[storeys, *bounds]!r}")
    if storeys <= up_to:  # over the range itself, a constant of the tree
        span = range(*bounds)
        static = ast.For(target=node.target, iter=ast.copy_location(ast.Constant(span), loop), body=node.body,
                         orelse=[])
        with ctx.loop_scope_guard(is_static=True):
            return ast_transformer.ASTTransformer.build_static_for(ctx, ast.copy_location(static, node), False)
    loop_range = ast.Call(func=ast.copy_location(ast.Name(id="range", ctx=ast.Load()), loop.func),
                          args=loop.args[1:], keywords=[])
    plain = ast.For(target=node.target, iter=ast.copy_location(loop_range, loop), body=node.body, orelse=[])
    with ctx.loop_scope_guard():
        return ast_transformer.ASTTransformer.build_range_for(ctx, ast.copy_location(plain, node))


def install() -> None:
    """Memoise the front end's pure work (before the first kernel is built; idempotent), and
    add `unrolled` loops."""
    ast_transformer.ASTTransformer.build_For = staticmethod(build_for)
    ast_transformer_utils.ASTTransformerContext.get_pos_info = pos_info
    kernel_impl.ast = ReparsingAst()
    for name in ("getsourcelines", "getsourcefile"):
        read = getattr(kernel_impl, name)
        if not hasattr(read, "cache_info"):  # not memoised yet
            setattr(kernel_impl, name, functools.cache(read))
