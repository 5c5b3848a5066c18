<?xml version="1.0"?>
<!-- no link at all (the line marked ERR is where the error must point) -->
<robot name="bad"> <!-- ERR -->
<joint name="j" type="fixed"><parent link="a"/><child link="b"/></joint>
</robot>
