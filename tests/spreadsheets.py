"""Workbooks written for tests by the ordinary writers (openpyxl for .xlsx, odfpy for .ods)."""

from __future__ import annotations

import io
from collections.abc import Sequence
from datetime import date, datetime


def xlsx_bytes(sheets: dict[str, Sequence[Sequence[object]]]) -> bytes:
    """An .xlsx with one sheet per entry; None is an empty cell, datetimes are date cells."""
    import openpyxl

    workbook = openpyxl.Workbook(write_only=True)
    for name, rows in sheets.items():
        sheet = workbook.create_sheet(name)
        for row in rows:
            sheet.append(list(row))
    buffer = io.BytesIO()
    workbook.save(buffer)
    return buffer.getvalue()


def ods_bytes(sheets: dict[str, Sequence[Sequence[object]]]) -> bytes:
    """An .ods with one sheet per entry (numbers as float cells, datetimes as date cells)."""
    from odf.opendocument import OpenDocumentSpreadsheet
    from odf.table import Table, TableCell, TableRow
    from odf.text import P

    doc = OpenDocumentSpreadsheet()
    for name, rows in sheets.items():
        table = Table(name=name)
        for row in rows:
            tr = TableRow()
            for value in row:
                if value is None:
                    cell = TableCell()
                elif isinstance(value, bool) or not isinstance(value, (int, float, datetime, date)):
                    cell = TableCell(valuetype="string")
                    cell.addElement(P(text=str(value)))
                elif isinstance(value, (datetime, date)):
                    text = (value.isoformat(timespec="seconds") if isinstance(value, datetime)
                            else value.isoformat())
                    cell = TableCell(valuetype="date", datevalue=text)
                    cell.addElement(P(text=text))
                else:
                    cell = TableCell(valuetype="float", value=repr(float(value)))
                    cell.addElement(P(text=repr(float(value))))
                tr.addElement(cell)
            table.addElement(tr)
        doc.spreadsheet.addElement(table)
    buffer = io.BytesIO()
    doc.write(buffer)
    return buffer.getvalue()
