"""``mocapctl devices``: every device driver, its capabilities and options."""

import click

from mocapctl import options


@click.command("devices")
@options.json_opt
def devices(as_json):
    """List the device drivers (URI schemes) with their capabilities and options.

    Opens no device. Third-party drivers appear here once installed (entry-point
    group mocapctl.drivers).
    """
    import hal

    found = hal.query_drivers()
    if as_json:
        import orjson

        click.echo(orjson.dumps([d.to_dict() for d in found], option=orjson.OPT_INDENT_2).decode())
        return
    for d in found:
        click.echo(f"{d.scheme}  ({d.origin})")
        if d.error:
            click.echo(f"    unavailable: {d.error}")
            continue
        click.echo(f"    {d.description}")
        click.echo(f"    kind: {d.kind}; realtime: {'yes' if d.realtime_capable else 'no'}")
        click.echo(f"    uri: {d.scheme}:<{d.path_help}>[?key=value&...]")
        for o in d.options:
            default = "" if o.default is None else f" (default {o.default})"
            click.echo(f"      {o.name}={o.type_name}{default}: {o.help}")
