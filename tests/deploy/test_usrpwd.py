"""User/password authentication on deploy/security/router-usrpwd-acl.json5, with the template
dictionary's placeholders replaced (as the lab must): the dictionary's login opens a session,
a wrong password, the template's placeholder or no login does not."""

from __future__ import annotations

import json

import pytest
import zenoh

from tests.deploy.deploy_helpers import DEPLOY, host_config, localized, usrpwd_dictionary


@pytest.fixture
def usrpwd_router(router_process, zenoh_endpoint, tmp_path):
    dictionary, password = usrpwd_dictionary(tmp_path)
    config = localized(DEPLOY / "security" / "router-usrpwd-acl.json5", tmp_path / "router.json5",
                       {"/etc/armhand/users.txt": str(dictionary)})
    router_process(config, zenoh_endpoint)
    return zenoh_endpoint, password


@pytest.mark.parametrize("identity", ["alice", "arm-pc", "coordinator"])
def test_login_from_the_dictionary_connects(usrpwd_router, tmp_path, identity):
    endpoint, password = usrpwd_router
    with zenoh.open(host_config(identity, "usrpwd", tmp_path, endpoint, password=password)) as session:
        assert session.info.routers_zid()


@pytest.mark.parametrize(
    "login", [{"user": "alice", "password": "wrong"}, {"user": "alice", "password": "change-me-alice"}, None]
)
def test_wrong_or_missing_login_is_refused(usrpwd_router, tmp_path, login):
    endpoint, password = usrpwd_router
    config = host_config("alice", "usrpwd", tmp_path, endpoint, password=password)
    config.insert_json5("transport/auth/usrpwd", json.dumps(login or {"user": None, "password": None}))
    with pytest.raises(zenoh.ZError):
        zenoh.open(config).close()
