"""Typed dependencies: the settings, the store and the dispatcher of the app."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from .dispatcher import Dispatcher
from .settings import Settings
from .store import Store


async def get_settings(request: Request) -> Settings:
    return request.app.state.settings


async def get_store(request: Request) -> Store:
    return request.app.state.store


async def get_dispatcher(request: Request) -> Dispatcher:
    return request.app.state.dispatcher


SettingsDep = Annotated[Settings, Depends(get_settings)]
StoreDep = Annotated[Store, Depends(get_store)]
DispatcherDep = Annotated[Dispatcher, Depends(get_dispatcher)]
