"""User/password authentication on deploy/security/router-usrpwd-acl.json5: the dictionary's
login opens a session, a wrong password or no login does not."""

from __future__ import annotations

import json

import pytest
import zenoh
from deploy_helpers import DEPLOY, host_config, localized


@pytest.fixture
def usrpwd_router(router_process, zenoh_endpoint, tmp_path):
    config = localized(DEPLOY / "security" / "router-usrpwd-acl.json5", tmp_path / "router.json5",
                       {"/etc/armhand/users.txt": str(DEPLOY / "security" / "users.txt")})
    router_process(config, zenoh_endpoint)
    return zenoh_endpoint


def test_login_from_the_dictionary_connects(usrpwd_router, tmp_path):
    with zenoh.open(host_config("operator", "usrpwd", tmp_path, usrpwd_router)) as session:
        assert session.info.routers_zid()


@pytest.mark.parametrize("login", [{"user": "operator", "password": "wrong"}, None])
def test_wrong_or_missing_login_is_refused(usrpwd_router, tmp_path, login):
    config = host_config("operator", "usrpwd", tmp_path, usrpwd_router)
    config.insert_json5("transport/auth/usrpwd", json.dumps(login or {"user": None, "password": None}))
    with pytest.raises(zenoh.ZError):
        zenoh.open(config).close()
