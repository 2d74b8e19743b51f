"""A TCP link that a test can cut and restore: it forwards every connection made to `--listen`
to `--to`, both ways, and takes commands on stdin, one a line:

- `cut`: every connection is closed and no new one is taken (the port refuses), as when a
  cable is pulled and the peers see their connections drop;
- `restore`: connections are taken again.

It prints `listening` when it first takes connections, `connected` for each one it forwards,
and `cut` / `restored` when a command is done, each on a line of its own."""

import argparse
import asyncio
import sys


def host_port(text):
    host, port = text.rsplit(":", 1)
    return host, int(port)


async def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--listen", required=True, help="HOST:PORT to take connections on")
    ap.add_argument("--to", required=True, help="HOST:PORT to forward them to")
    args = ap.parse_args()
    (lhost, lport), (thost, tport) = host_port(args.listen), host_port(args.to)
    open_links = set()

    def say(line):
        print(line, flush=True)

    async def pipe(reader, writer):
        try:
            while data := await reader.read(65536):
                writer.write(data)
                await writer.drain()
        except (ConnectionError, asyncio.CancelledError):
            pass
        finally:
            writer.close()

    async def forward(client_reader, client_writer):
        try:
            server_reader, server_writer = await asyncio.open_connection(thost, tport)
        except OSError:
            client_writer.close()
            return
        say("connected")
        tasks = (asyncio.ensure_future(pipe(client_reader, server_writer)),
                 asyncio.ensure_future(pipe(server_reader, client_writer)))
        link = (tasks, client_writer, server_writer)
        open_links.add(link)
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        for t in tasks:
            t.cancel()
        open_links.discard(link)

    server = await asyncio.start_server(forward, lhost, lport)
    say("listening")
    loop = asyncio.get_running_loop()
    while line := await loop.run_in_executor(None, sys.stdin.readline):
        command = line.strip()
        if command == "cut" and server is not None:
            server.close()
            server = None
            for tasks, a, b in list(open_links):
                for t in tasks:
                    t.cancel()
                a.transport.abort()
                b.transport.abort()
            open_links.clear()
            say("cut")
        elif command == "restore" and server is None:
            server = await asyncio.start_server(forward, lhost, lport)
            say("restored")


if __name__ == "__main__":
    asyncio.run(main())
