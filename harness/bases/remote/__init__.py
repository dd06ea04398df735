"""`base=remote`: a frozen base served by another process over HTTP/JSON (a real VLA, or
`harness serve-base`). `client` is the base, `wire` the format both sides speak, `server`
the local stand-in that serves the scripted reference. Registered by name, so listing the
bases imports neither side."""

from harness.kernel.catalog import BASES

BASES.register("remote", "harness.bases.remote.client:RemoteBase",
               "harness.bases.remote.client:RemoteSettings")
